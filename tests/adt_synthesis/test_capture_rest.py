"""The registration resting on the capture (adt_synthesis.capture_rest) on the generic Face
with a hinge-jaw motion the generic ADT does not contain: the jaw put on the capture as one
rigid body, the face blended after it."""

import numpy as np
import pytest

from adt_synthesis._blend_weights import fitted_weights, screw_fraction
from adt_synthesis.capture_rest import blended_part, fitted_blend, rigid_part_on_scan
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


def _hinge_motion(h):
    """(4, 4): the hinge h turned by its whole angle at the family's widest opening."""
    from scipy.spatial.transform import Rotation

    M = np.eye(4)
    R = Rotation.from_rotvec(h.axis * h.angle(OPEN_JAW_MAX)).as_matrix()
    M[:3, :3], M[:3, 3] = R, h.pivot - R @ h.pivot
    return M


def test_a_fraction_of_a_screw_motion_turns_by_that_fraction_of_its_angle():
    from fitting.rigid import transform_points
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    V0 = scene.world_points("Face")
    h = random_hinge(np.random.default_rng(3), V0, fps)
    M = _hinge_motion(h)
    M[:3, 3] += 2.0 * h.axis                  # and a slide along the axis: a screw, not a hinge
    X = V0[:50]
    assert np.allclose(screw_fraction(M, X, np.ones(50)), transform_points(M, X), atol=1e-9)
    assert np.allclose(screw_fraction(M, X, np.zeros(50)), X, atol=1e-12)
    half = screw_fraction(M, X, np.full(50, 0.5))
    assert np.allclose(screw_fraction(M, half, np.full(50, 0.5)), transform_points(M, X), atol=1e-9)


def test_the_blend_weight_fitted_to_a_noise_free_hinge_is_the_hinge_s_own():
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    V0, F = scene.world_points("Face"), scene.node("Face").triangles()
    wt = jaw_weight(V0, F, fps)
    h = random_hinge(np.random.default_rng(7), V0, fps)
    Vt = V0 + hinge_displacement(V0, wt, h, OPEN_JAW_MAX)
    moving = np.linalg.norm(Vt - V0, axis=1) > 0.5
    start = (wt > 0.5).astype(np.float64)     # the part alone, no blend: 0.14 off on the moving skin
    w, info = fitted_weights(V0, F, _hinge_motion(h), start, moving | (wt > 0), *_scan(Vt, F))
    # with the hinge's own motion the fitted weight is 0.023-0.029 off on the moving skin over
    # 20 random hinges (this one 0.025), the scan seeing 97.5-100 % of it (bench/threshold_spread.py
    # --seeds 1-20 capture_rest); bounds: the worst plus 20 %, the seen share's lowest less 0.05
    assert np.abs(start - wt)[moving].mean() > 0.1
    assert np.abs(w - wt)[moving].mean() < 0.035
    assert info["seen"] > 0.93


def test_the_blend_fitted_to_the_capture_beats_the_harmonic_one(hinge):
    V0, F, Vt, Yw = hinge
    P, N = _scan(Vt, F)
    part = rigid_part_on_scan(V0, Yw, P, N)
    harmonic = np.linalg.norm(blended_part(V0, F, Yw, part) - Vt, axis=1).mean()
    Y, info = fitted_blend(V0, F, Yw, part, P, N)
    moved = np.linalg.norm(Yw - V0, axis=1)
    quiet = moved < 0.05 * np.percentile(moved, 99)
    assert np.array_equal(Y[quiet], Yw[quiet])
    # over the 15 of 20 random hinges whose part lands (ICP rmse 0.69-0.83 mm) the fitted blend
    # leaves 0.37-0.51 of the harmonic blend's error over the Face (this one 0.40: 0.44 ->
    # 0.18 mm), the scan seeing 89-97 % of the fitted zone; on the 5 that miss (rmse 1.9-2.1)
    # it sees 26-44 % and is worse (1.16-1.40x) or, under 30 % seen, falls back to the harmonic
    # blend (bench/threshold_spread.py --seeds 1-20 capture_rest).  Bounds: the worst landing
    # plus 20 %, and the seen share between the two groups
    assert info["blend"] == "fitted"
    assert np.linalg.norm(Y - Vt, axis=1).mean() < 0.61 * harmonic
    assert info["seen"] > 0.6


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
