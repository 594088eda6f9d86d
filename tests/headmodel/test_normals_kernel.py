"""Vertex normals through the compiled sums are the numpy formula's, bit for bit."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from headmodel.geometry import vertex_normals
from headmodel.generic import load_generic_head


def _numpy_normals(V, F):
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    out = np.zeros_like(V, dtype=np.float64)
    for k in range(3):
        np.add.at(out, F[:, k], n)
    ln = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, ln, out=np.zeros_like(out), where=ln > 0)


def test_every_mesh_of_the_generic_head():
    scene, _ = load_generic_head()
    shapes = [s.geometry for s, _ in scene.shapes() if len(s.geometry.triangles())]
    assert len(shapes) >= 5
    for ifs in shapes:
        np.testing.assert_array_equal(vertex_normals(ifs.points, ifs.triangles()),
                                      _numpy_normals(ifs.points, ifs.triangles()))


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 300), st.integers(1, 600), st.floats(1e-3, 1e3))
def test_random_meshes_with_shared_and_repeated_corners(seed, n, t, scale):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, 3)) * scale
    F = rng.integers(0, n, size=(t, 3))               # repeated corners: degenerate triangles too
    np.testing.assert_array_equal(vertex_normals(V, F), _numpy_normals(V, F))


def test_float32_points_and_bad_indices_behave_as_numpy_does():
    V = np.random.default_rng(1).normal(size=(10, 3)).astype(np.float32)
    F = np.array([[0, 1, 2], [2, 3, 4]])
    np.testing.assert_array_equal(vertex_normals(V, F), _numpy_normals(V, F))
    with pytest.raises(IndexError):
        vertex_normals(V.astype(np.float64), np.array([[0, 1, 10]]))
