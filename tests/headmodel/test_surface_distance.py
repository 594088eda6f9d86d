"""Point-to-surface distances: brute force on tiny meshes, libigl on a sphere, signs, stats."""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from headmodel.surface_distance import (closest_on_triangles, distance_stats, normal_deviation_deg, on_boundary,
                                        point_to_surface, signed_point_to_surface)


def _brute_closest(p, a, b, c):
    """Closest point on one triangle: the plane projection if it falls inside, else the best
    of the three clamped segment projections (an independent, slow formulation)."""
    n = np.cross(b - a, c - a)
    cands = []
    if np.dot(n, n) > 1e-18:
        q = p - np.dot(p - a, n) / np.dot(n, n) * n
        # inside test by same-side signs of sub-triangle normals
        s = [np.dot(np.cross(v1 - v0, q - v0), n) for v0, v1 in ((a, b), (b, c), (c, a))]
        if min(s) >= 0:
            cands.append(q)
    for u, v in ((a, b), (b, c), (c, a)):
        e = v - u
        t = 0.0 if np.dot(e, e) == 0 else np.clip(np.dot(p - u, e) / np.dot(e, e), 0, 1)
        cands.append(u + t * e)
    cands = np.array(cands)
    return cands[np.argmin(np.linalg.norm(cands - p, axis=1))]


def _octahedron():
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    V = V * [30.0, 45.0, 25.0] + np.array([[2, 1, 0], [0, -3, 1], [1, 2, 2], [-2, 0, 1], [0, 1, -2], [3, 0, 0]])
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return V, F


def _sphere(radius=100.0, resolution=40):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(radius, resolution)
    return np.asarray(m.vertices), np.asarray(m.triangles).astype(np.int64)


def test_matches_brute_force_on_a_tiny_mesh():
    V, F = _octahedron()
    P = np.random.default_rng(3).normal(scale=40.0, size=(400, 3))
    dist, closest, tri, bary = point_to_surface(P, V, F)
    for i, p in enumerate(P):
        best = min((_brute_closest(p, *V[f]) for f in F), key=lambda q: np.linalg.norm(q - p))
        assert dist[i] == pytest.approx(np.linalg.norm(best - p), abs=1e-6)
        assert np.allclose(closest[i], best, atol=1e-4) or dist[i] == pytest.approx(np.linalg.norm(best - p), abs=1e-9)
    assert np.allclose(np.einsum("ik,ikj->ij", bary, V[F[tri]]), closest, atol=1e-9)
    assert (bary >= -1e-12).all() and np.allclose(bary.sum(1), 1.0)
    assert tri.dtype == np.int64 and tri.min() >= 0 and tri.max() < len(F)


finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)


@given(arrays(np.float64, (4, 3), elements=finite))
# a sliver 1e-6 mm high and 20 mm long, the point on its long edge: the region test alone was 4e-4 mm off
@example(np.array([[0.0, 0, 0], [1.72820882, 0, 0], [3.0, 1e-6, 0], [-17.0, 0, 0]]))
def test_fuzz_closest_on_one_triangle_is_brute_force(x):
    p, a, b, c = x
    q, bary = closest_on_triangles(p[None], a[None], b[None], c[None])
    best = _brute_closest(p, a, b, c)
    assert np.linalg.norm(q[0] - p) == pytest.approx(np.linalg.norm(best - p), abs=1e-6)
    assert np.allclose(bary[0] @ np.stack([a, b, c]), q[0], atol=1e-6)


def test_agrees_with_libigl_on_a_sphere():
    import igl

    V, F = _sphere()
    P = np.random.default_rng(0).normal(scale=80.0, size=(5000, 3))
    dist, closest, _, _ = point_to_surface(P, V, F)
    sq, _, C = igl.point_mesh_squared_distance(P, V, F)
    assert np.allclose(dist, np.sqrt(sq), atol=1e-5)


def test_far_from_the_origin_keeps_precision():
    V, F = _octahedron()
    P = np.random.default_rng(1).normal(scale=40.0, size=(200, 3))
    far = np.array([1e6, -2e6, 5e5])
    d0 = point_to_surface(P, V, F)[0]
    d1 = point_to_surface(P + far, V + far, F)[0]
    assert np.allclose(d0, d1, atol=1e-6)


def test_signed_distance_sign_on_closed_and_open_meshes():
    V, F = _sphere(50.0, 30)
    rng = np.random.default_rng(2)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = rng.uniform(20, 80, size=(2000, 1))
    sd, _, _, _ = signed_point_to_surface(u * r, V, F)
    outside = r[:, 0] > 51.0
    inside = r[:, 0] < 48.0
    assert (sd[outside] > 0).all() and (sd[inside] < 0).all()
    # an open square sheet facing +z: above positive, below negative, also beyond its edges
    g = np.linspace(-10, 10, 6)
    X, Y = np.meshgrid(g, g)
    Vp = np.stack([X.ravel(), Y.ravel(), np.zeros(36)], 1)
    idx = np.arange(36).reshape(6, 6)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    Fp = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    Q = np.array([[0, 0, 3.0], [0, 0, -3.0], [12, 0, 1.0], [12, 12, -1.0], [3.3, -4.1, 0.5]])
    sq = signed_point_to_surface(Q, Vp, Fp)[0]
    assert np.sign(sq).tolist() == [1, -1, 1, -1, 1]
    assert sq[0] == pytest.approx(3.0) and sq[2] == pytest.approx(np.hypot(2, 1))


def test_distance_stats_known_values_and_empty():
    s = distance_stats([0.0, -1.0, 2.0, 3.0, 4.0])
    assert s["median"] == 2.0 and s["mean"] == 2.0 and s["max"] == 4.0
    assert s["rms"] == pytest.approx(np.sqrt(6.0)) and s["p95"] == pytest.approx(3.8)
    assert set(s) == {"median", "mean", "p95", "max", "rms"}
    assert all(np.isnan(v) for v in distance_stats([]).values())


def test_normal_deviation_degrees():
    V = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [10, 10, 0]], float)
    F = np.array([[0, 1, 2], [1, 3, 2]])
    P = np.array([[2.0, 2.0, 1.0], [7.0, 6.0, -1.0], [5.0, 5.0, 0.0]])
    t = np.radians(30)
    N = np.array([[0, np.sin(t), np.cos(t)], [0, 0, -2.0], [1.0, 0, 0]])
    assert np.allclose(normal_deviation_deg(P, N, V, F), [30, 0, 90])
    assert np.allclose(normal_deviation_deg(P, N, V, F, oriented=True), [30, 180, 90])


def test_bad_shapes_are_refused():
    V, F = _octahedron()
    with pytest.raises(ValueError, match="points"):
        point_to_surface(np.zeros((3, 2)), V, F)
    with pytest.raises(ValueError, match="indices"):
        point_to_surface(np.zeros((3, 3)), V, F + 10)
    d, c, t, b = point_to_surface(np.zeros((0, 3)), V, F)
    assert d.shape == (0,) and c.shape == (0, 3) and t.shape == (0,) and b.shape == (0, 3)


def _sheet(n=10):
    """A flat n x n vertex sheet over [0, n-1]^2 in z = 0: (V, 3), (F, 3)."""
    g = np.stack(np.meshgrid(np.arange(float(n)), np.arange(float(n))), -1).reshape(-1, 2)
    idx = np.arange(n * n).reshape(n, n)
    F = np.concatenate([np.c_[idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()],
                        np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]])
    return np.c_[g, np.zeros(len(g))], F


def test_on_boundary_is_the_points_beyond_an_open_sheet():
    V, F = _sheet()
    rng = np.random.default_rng(3)
    P = np.c_[rng.uniform(-3.0, 12.0, (4000, 2)), rng.normal(0.0, 0.5, 4000)]
    _, _, tri, bary = point_to_surface(P, V, F)
    beyond = (P[:, 0] < 0) | (P[:, 0] > 9) | (P[:, 1] < 0) | (P[:, 1] > 9)
    assert 0.2 < beyond.mean() < 0.8
    assert np.array_equal(on_boundary(F, tri, bary), beyond)


def test_on_boundary_closed_mesh_has_none_and_a_hole_has_its_rim():
    V, F = _sphere(resolution=20)
    rng = np.random.default_rng(4)
    P = rng.normal(size=(3000, 3)) * 120.0
    _, _, tri, bary = point_to_surface(P, V, F)
    assert not on_boundary(F, tri, bary).any()
    # cut a cap off: points over the hole find its rim, the rest do not
    cap = V[F].mean(axis=1)[:, 2] > 80.0
    _, _, tri, bary = point_to_surface(P, V, F[~cap])
    rim = on_boundary(F[~cap], tri, bary)
    over_hole = (P[:, 2] > 0) & (np.hypot(P[:, 0], P[:, 1]) / np.abs(P[:, 2]) < 0.3)
    assert rim[over_hole].mean() > 0.9 and rim[P[:, 2] < -20].sum() == 0
