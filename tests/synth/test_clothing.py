"""The synthetic person's shirt: under the neck, wider than the head, facing out, behind the
board; photos without one stay as they were."""

import numpy as np
import pytest

from headmodel.generic import load_generic_head
from headmodel.geometry import vertex_normals
from synth.clothing import pressed_behind, shirt_colour, shirt_mesh


@pytest.fixture(scope="module")
def face_points():
    scene, _ = load_generic_head()
    return scene.node("Face").points


@pytest.mark.parametrize("seed", range(5))
def test_shirt_hangs_under_the_neck_and_is_wider_than_the_head(face_points, seed):
    V, F = shirt_mesh(face_points, np.random.default_rng(seed))
    y0 = face_points[:, 1].min()
    assert V[:, 1].max() <= y0 + 18.0 + 1e-9                    # the collar just hides the cut
    head_width = np.ptp(face_points[:, 0])
    assert np.ptp(V[:, 0]) > 1.8 * head_width
    n = vertex_normals(V, F)
    axis = V - V.mean(axis=0)
    axis[:, 1] = 0.0
    assert (np.sum(n * axis, axis=1) > 0).mean() > 0.95          # facing out, not in
    assert F.min() == 0 and F.max() == len(V) - 1


def test_pressed_behind_keeps_the_cloth_behind_the_board():
    pose = np.eye(4)                                              # board frame = world; +z into the person
    V = np.array([[10.0, 10.0, -30.0], [10.0, 10.0, 40.0], [500.0, 10.0, -30.0]])
    out = pressed_behind(V, pose, (0.0, 100.0, 0.0, 100.0), margin=10.0)
    assert out[0, 2] == pytest.approx(10.0)                       # was in front, inside the board: pushed back
    np.testing.assert_array_equal(out[1], V[1])                   # already behind
    np.testing.assert_array_equal(out[2], V[2])                   # beside the board


def test_shirt_colours_are_valid_and_varied():
    rng = np.random.default_rng(0)
    cols = np.array([shirt_colour(rng) for _ in range(200)])
    assert cols.min() >= 0.0 and cols.max() <= 1.0
    assert np.ptp(cols, axis=0).min() > 0.5                       # every channel spans a wide range
