"""The registration resting on the capture (adt_synthesis.capture_rest) on the generic Face
with a hinge-jaw motion the generic ADT does not contain: the jaw put on the capture as one
rigid body, the face blended after it."""

import numpy as np
import pytest

from adt_synthesis.capture_rest import blended_part, rigid_part_on_scan
from headmodel.errors import InputError
from helpers.capture_families import OPEN_JAW_MAX, HingeJaw, hinge_displacement, jaw_weight, random_hinge


@pytest.fixture(scope="module")
def hinge():
    """(V0, F, Vt, Yw): the generic Face, the same turned by a random hinge at the family's
    widest opening, and a wrong registration of it: the same jaw turned as far about a
    pivot 60 mm lower, as a generic family about its own pivot would put it."""
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    V0, F = scene.world_points("Face"), scene.node("Face").triangles()
    w = jaw_weight(V0, F, fps)
    h = random_hinge(np.random.default_rng(7), V0, fps)
    Vt = V0 + hinge_displacement(V0, w, h, OPEN_JAW_MAX)
    wrong = HingeJaw(h.pivot + [0.0, -60.0, 0.0], h.axis, h.max_angle, h.power)
    return V0, F, Vt, V0 + hinge_displacement(V0, w, wrong, OPEN_JAW_MAX)


def _scan(V, F):
    """The mesh's own vertices and normals as a noise-free scan."""
    from headmodel.geometry import vertex_normals

    return V, vertex_normals(V, F)


def test_the_part_moved_furthest_lands_where_the_capture_shows_it(hinge):
    V0, F, Vt, Yw = hinge
    P, N = _scan(Vt, F)
    ids, pos, rmse, _ = rigid_part_on_scan(V0, Yw, P, N)
    before = np.linalg.norm(Yw[ids] - Vt[ids], axis=1).mean()
    after = np.linalg.norm(pos - Vt[ids], axis=1).mean()
    # the wrong pivot leaves the part 10 mm off; as one rigid body on the capture 1.2 mm
    # (what is left: its border vertices, which the hinge turns by less than the whole angle).
    # Over 20 random hinges 15 land like this one (0.09-0.12 of the error left, ICP rmse
    # 0.69-0.83 mm) and 5 miss (0.58-2.1 of it, rmse 1.94-2.07: three of them under the old
    # 2.0 mm): the rmse bound now sits between the two (docs/thresholds_synthesis.md)
    assert before > 8.0
    assert after < 0.2 * before, (before, after)
    assert rmse < 1.2


def test_the_face_follows_the_part_and_keeps_what_barely_moves(hinge):
    V0, F, Vt, Yw = hinge
    P, N = _scan(Vt, F)
    part = rigid_part_on_scan(V0, Yw, P, N)
    Y = blended_part(V0, F, Yw, part)
    moved = np.linalg.norm(Yw - V0, axis=1)
    quiet = moved < 0.05 * np.percentile(moved, 99)
    assert np.array_equal(Y[quiet], Yw[quiet])
    # 1.20 -> 0.44 mm over the Face (0.33-0.37 of it on the 15 landing hinges of 20): the
    # harmonic weight is not the hinge's own
    assert np.linalg.norm(Y - Vt, axis=1).mean() < 0.5 * np.linalg.norm(Yw - Vt, axis=1).mean()


def test_a_capture_without_motion_has_no_part_to_move(hinge):
    V0, F, Vt, _ = hinge
    P, N = _scan(V0, F)
    assert rigid_part_on_scan(V0, V0 + 0.1, P, N) is None


def test_mismatched_shapes_are_refused_with_the_reason(hinge):
    V0, F, Vt, Yw = hinge
    with pytest.raises(InputError, match="do not agree"):
        rigid_part_on_scan(V0, Yw[:-1], Vt, Vt)
    with pytest.raises(InputError, match="normals"):
        rigid_part_on_scan(V0, Yw, Vt, Vt[:-1])
