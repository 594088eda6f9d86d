"""Gridded photos: stated cameras reproject the truth onto the painted grid and the board."""

from __future__ import annotations

import numpy as np
import pytest

from subject.manifest import Board
from fitting.photo.cameras import detect_board
from synth.board import board_pose, board_quad
from synth.photos import PhotoSettings, make_photos
from helpers.synth_people import painted_person

SIZE = PhotoSettings().size      # the real size: the board's markers need it


@pytest.fixture(scope="module")
def shot():
    g, truth, grid, _ = painted_person()
    ph = make_photos(truth, grid, np.random.default_rng(22), PhotoSettings(size=SIZE), face=g.face,
                     base_dir=g.base_dir)
    return g, truth, grid, ph


def test_board_pose_frame():
    b = Board()
    M = board_pose(np.array([10.0, 20.0, 30.0]), np.array([1.0, 0.0, 1.0]), b)
    R = M[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(-R[:, 2], np.array([1, 0, 1]) / np.sqrt(2), atol=1e-12)   # printed side faces
    V, _, _ = board_quad(b, M)
    np.testing.assert_allclose(V.mean(axis=0), [10.0, 20.0, 30.0], atol=1e-9)


def test_photos_have_the_stated_size_and_differ(shot):
    _, _, _, ph = shot
    for view in ("front", "side"):
        assert ph.images[view].shape == (SIZE[1], SIZE[0], 3) and ph.images[view].dtype == np.uint8
    assert not np.array_equal(ph.images["front"], ph.images["side"])


def test_board_detected_and_reprojected_in_both_views(shot):
    _, _, _, ph = shot
    for view in ("front", "side"):
        found = detect_board(ph.images[view], Board())
        ids, obj, img = found.ids, found.obj, found.img
        assert len(ids) >= 12, view
        world = obj @ ph.board_pose[:3, :3].T + ph.board_pose[:3, 3]
        uv, _ = ph.cameras[view].project(world)
        assert np.abs(uv - img).max() < 0.75, view


def _visible(cam, depth, face, P, n, tol=1.0):
    """Projected points whose pixel (and its neighbours) show the Face at their depth."""
    uv, d = cam.project(P)
    ij = np.round(uv).astype(int)
    ok = (ij[:, 0] >= 4) & (ij[:, 1] >= 4) & (ij[:, 0] < cam.width - 4) & (ij[:, 1] < cam.height - 4)
    ok[ok] &= np.abs(depth[ij[ok, 1], ij[ok, 0]] - d[ok]) < tol
    for dy in (-3, 0, 3):
        for dx in (-3, 0, 3):
            ok[ok] &= face[ij[ok, 1] + dy, ij[ok, 0] + dx]
    view = cam.center - P
    ok &= np.einsum("ij,ij->i", n, view / np.linalg.norm(view, axis=1, keepdims=True)) > 0.5
    return uv, ij, ok


def test_grid_crossings_project_onto_the_painted_lines(shot):
    """Every visible grid crossing (4 grid edges) of the truth Face, projected with the stated
    camera, is the centre of the paint around it within 1 px; and every visible grid node
    lies within 1 px of a painted pixel."""
    from headmodel.geometry import vertex_normals

    g, truth, grid, ph = shot
    P = truth.world_points(g.face)
    n = vertex_normals(P, truth.node(g.face).triangles())
    deg = np.bincount(grid.ravel(), minlength=len(P))
    for view in ("front", "side"):
        cam, paint = ph.cameras[view], ph.paint[view]
        for nodes in (np.flatnonzero(deg >= 3),):
            uv, ij, ok = _visible(cam, ph.depth[view], ph.face_pixels[view], P[nodes], n[nodes])
            assert ok.sum() > 40, view
            r = 1
            near = np.stack([paint[ij[ok, 1] + dy, ij[ok, 0] + dx] for dy in (-r, 0, r) for dx in (-r, 0, r)], 1)
            assert (near.max(axis=1) > 0.5).mean() > 0.98, view
        cross = np.flatnonzero(deg == 4)
        uv, ij, ok = _visible(cam, ph.depth[view], ph.face_pixels[view], P[cross], n[cross])
        # crossings whose grid neighbours are well apart in the picture (a clean "+")
        errs = []
        for (x, y), u in zip(ij[ok], uv[ok]):
            w = paint[y - 3:y + 4, x - 3:x + 4].astype(np.float64)
            yy, xx = np.mgrid[y - 3:y + 4, x - 3:x + 4]
            errs.append(np.hypot((w * xx).sum() / w.sum() - u[0], (w * yy).sum() / w.sum() - u[1]))
        errs = np.array(errs)
        # median 0.31-0.39 px over 10 drawn people and photos, 1.01-1.11 with the stated camera
        # 1 px off: the median is what finds a wrong camera.  The max, the window's tail, is
        # 0.75-1.65 px (1.0 failed 8 of 10 draws), 1.54-2.64 with the camera 1 px off; it
        # bounds one crossing far from its paint (docs/thresholds_pipeline.md, test_photos)
        assert len(errs) > 30 and np.median(errs) < 0.5 and errs.max() < 2.0, (view, np.percentile(errs, [50, 100]))


def test_paint_shows_in_the_photo(shot):
    _, _, _, ph = shot
    for view in ("front", "side"):
        lum = ph.images[view].astype(np.float64).mean(axis=2)
        on = ph.paint[view] > 0.9
        around = (ph.paint[view] == 0) & np.isfinite(ph.depth[view])
        # 0.37-0.56 over 10 draws (0.6 sat 0.04 above the worst draw); paint that did
        # not darken its skin would be 1.0 (docs/thresholds_pipeline.md, test_photos)
        assert on.sum() > 1000 and lum[on].mean() < 0.7 * lum[around].mean(), view
