"""Framing options of the synthetic photos: the head off-centre (PhotoSettings.aim_offset_mm)
and a forearm over part of the board (PhotoSettings.board_cover, synth.board.board_cover_box)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fitting.photo.cameras import detect_board
from subject.manifest import Board
from synth.board import board_cover_box, board_pose, board_quad
from synth.photos import PhotoSettings, make_photos, photo_rig
from helpers.synth_people import painted_person


@pytest.fixture(scope="module")
def person():
    return painted_person()[:3]


def _head_in_frame(cams, P):
    """{view: (centre (2,) as a share of the width and height, height share)} of points P."""
    out = {}
    for v, cam in cams.items():
        uv, _ = cam.project(P)
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        out[v] = ((lo + hi) / 2 / [cam.width, cam.height], (hi[1] - lo[1]) / cam.height)
    return out


def test_aimed_off_the_head_the_head_sits_in_a_corner_and_all_stays_in_frame(person):
    g, truth, _ = person
    P = truth.world_points(g.face)
    s = PhotoSettings()
    pose0, cams0 = photo_rig(np.random.default_rng(5), P, s)
    pose1, cams1 = photo_rig(np.random.default_rng(5), P, replace(s, aim_offset_mm=(120.0, -80.0)))
    np.testing.assert_array_equal(pose0, pose1)                 # the same draws: the same board
    before, after = _head_in_frame(cams0, P), _head_in_frame(cams1, P)
    for v in cams0:
        # the picture's content moves left and up; the camera stands back, the head shrinks
        assert after[v][0][0] < before[v][0][0] - 0.08 and after[v][0][1] < before[v][0][1] - 0.06, (before[v], after[v])
        assert after[v][1] < before[v][1], (before[v], after[v])
        uv, _ = cams1[v].project(np.vstack([P, board_quad(s.board, pose1)[0]]))
        assert (uv >= 0).all() and (uv <= [cams1[v].width - 1, cams1[v].height - 1]).all(), v
    assert after["front"][0][0] < 1 / 3 and after["front"][0][1] < 1 / 3, after["front"]


def test_the_forearm_lies_in_front_of_the_board_over_its_near_side():
    b = Board()
    pose = board_pose(np.array([100.0, -150.0, 80.0]), np.array([1.0, 0.35, 1.0]), b)
    V, F = board_cover_box(b, pose, 0.25)
    q = (V - pose[:3, 3]) @ pose[:3, :3]                       # board frame
    assert (q[:, 2] < 0).all() and q[:, 2].max() == pytest.approx(-5.0)    # towards the cameras
    w = b.squares_x * b.square_mm
    assert q[:, 0].max() < 0.3 * w and q[:, 0].min() < 0 and q[:, 1].max() > b.squares_y * b.square_mm
    c = V.mean(axis=0)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    assert (np.einsum("ij,ij->i", n, V[F].mean(axis=1) - c) > 0).all()     # wound outwards


def test_the_forearm_hides_part_of_the_board_and_leaves_it_calibratable(person):
    g, truth, grid = person
    ph = make_photos(truth, grid, np.random.default_rng(22), replace(PhotoSettings(), board_cover=0.25),
                     face=g.face, base_dir=g.base_dir)
    n = {v: len(detect_board(ph.images[v], Board()).ids) for v in ph.images}
    # of 24 corners all are found without the arm (test_photos); with it 12 front, 16 side
    # (seed 21/22): about half and a third hidden, at least the 8 a calibration needs left
    assert all(8 <= k <= 18 for k in n.values()), n
