"""The compiled z-buffer loop draws what the numpy candidate arrays draw, bit for bit."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from headmodel import raster
from headmodel.camera import camera_preset
from headmodel.geometry import vertex_normals
from headmodel.render import scene_camera
from headmodel.generic import generic_dir, load_generic_head
from headmodel.scene_parts import scene_parts


def _both(xy, inv_z, F, w, h):
    fast = raster.rasterize(xy, inv_z, F, w, h)
    ref = raster.rasterize(xy, inv_z, F, w, h, compiled=False)
    return fast, ref


def _assert_same(fast, ref):
    np.testing.assert_array_equal(fast[0], ref[0])       # the triangle of every pixel
    np.testing.assert_array_equal(fast[1], ref[1])       # and its weights, to the last bit


@pytest.fixture(scope="module")
def head():
    scene, _ = load_generic_head()
    parts = scene_parts(scene, generic_dir(), {}, (0.8, 0.8, 0.8))
    offsets = np.cumsum([0] + [len(p.V) for p in parts])
    V = np.concatenate([p.V for p in parts])
    F = np.concatenate([p.F + o for p, o in zip(parts, offsets)])
    return V, F


@pytest.mark.parametrize("view", ["front", "side", "three_quarter"])
@pytest.mark.parametrize("size", [(256, 256), (641, 480)])
def test_the_generic_head_is_drawn_alike(head, view, size):
    V, F = head
    cam = camera_preset(view, V.min(axis=0), V.max(axis=0), size)
    xy, depth = cam.project(V)
    fast, ref = _both(xy, 1.0 / depth, F, *size)
    assert (ref[0] >= 0).mean() > 0.1                    # the head is in the picture
    _assert_same(fast, ref)


def test_shared_edges_and_equal_depths_go_to_the_same_triangle():
    # a fan of coplanar triangles at one depth, drawn twice: every tie on an edge and
    # every pixel of the copy is a tie, decided by the order rule
    angles = np.linspace(0, 2 * np.pi, 13)[:-1]
    xy = np.vstack([[32.0, 32.0], np.column_stack([32 + 30 * np.cos(angles), 32 + 30 * np.sin(angles)])])
    F = np.array([[0, 1 + i, 1 + (i + 1) % 12] for i in range(12)])
    F = np.vstack([F, F[::-1]])
    inv_z = np.full(len(xy), 0.01)
    fast, ref = _both(xy, inv_z, F, 64, 64)
    assert (ref[0] >= 12).sum() > 1000                   # the later copy wins the ties
    _assert_same(fast, ref)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.integers(8, 90), st.integers(8, 90))
def test_random_triangle_soups_are_drawn_alike(seed, n_tri, w, h):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-20, max(w, h) + 20, size=(3 * n_tri, 2))
    snap = rng.random(len(xy)) < 0.3                     # vertices on pixel centres: edge cases
    xy[snap] = np.round(xy[snap])
    inv_z = rng.choice([0.01, 0.02, rng.uniform(0.001, 0.05)], size=len(xy))
    inv_z[rng.random(len(xy)) < 0.05] = -1.0             # behind the camera: dropped
    F = rng.integers(0, len(xy), size=(n_tri, 3))
    fast, ref = _both(xy, inv_z, F, w, h)
    _assert_same(fast, ref)


def test_nothing_to_draw_gives_the_same_empty_buffers():
    xy = np.array([[5.0, 5.0], [5.0, 5.0], [9.0, 9.0]])            # a degenerate triangle
    for F in (np.array([[0, 1, 2]]), np.zeros((0, 3), np.int64)):
        fast, ref = _both(xy, np.full(3, 0.01), F, 16, 16)
        assert (ref[0] == -1).all()
        _assert_same(fast, ref)


def _batch(parts):
    """The parts as the one batch headmodel.render hands to raster.render."""
    offsets = np.cumsum([0] + [len(p.V) for p in parts])
    V = np.concatenate([p.V for p in parts])
    F = np.concatenate([p.F + o for p, o in zip(parts, offsets)])
    textures = [p.texture for p in parts if p.texture is not None]
    corner_uv = np.concatenate([p.corner_uv if p.texture is not None else np.zeros((len(p.F), 3, 2))
                                for p in parts])
    ids = np.cumsum([p.texture is not None for p in parts]) - 1
    tex_id = np.concatenate([np.full(len(p.F), k if p.texture is not None else -1) for p, k in zip(parts, ids)])
    albedo = np.concatenate([p.albedo for p in parts])
    normals = np.concatenate([vertex_normals(p.V, p.F) for p in parts])
    return V, F, albedo, corner_uv, tex_id, textures, normals


@pytest.mark.parametrize("view", ["front", "three_quarter", "side"])
def test_the_compiled_shading_is_the_numpy_shading_to_a_grey_level(view):
    scene, _ = load_generic_head()
    parts = scene_parts(scene, generic_dir(), {}, (0.8, 0.8, 0.8))
    assert any(p.texture is not None for p in parts) and any(p.texture is None for p in parts)
    cam = scene_camera(parts, view, (256, 256))
    V, F, albedo, corner_uv, tex_id, textures, normals = _batch(parts)
    bg = np.array([0.0, 0.0, 1.0])
    fast = raster.render(V, F, cam, albedo, corner_uv, tex_id, textures, bg, normals)
    ref = raster.render(V, F, cam, albedo, corner_uv, tex_id, textures, bg, normals, compiled=False)
    diff = np.abs(fast.astype(int) - ref.astype(int))
    assert diff.max() <= 1
    assert (diff.max(axis=2) > 0).mean() < 0.01
    plain = raster.render(V, F, cam, albedo, None, None, [], bg, normals)        # no textures at all
    np.testing.assert_allclose(plain, raster.render(V, F, cam, albedo, None, None, [], bg, normals,
                                                    compiled=False), atol=1)
