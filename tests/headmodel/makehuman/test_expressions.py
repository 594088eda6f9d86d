"""Ground-truth trajectories: neutral at 0, FAP units honoured, arcs where claimed."""

from __future__ import annotations

import numpy as np
import pytest

from headmodel.makehuman.expressions import MOTION_TABLE, build_expressions, capture_range, trajectory, trajectory_points
from headmodel.makehuman.generic import load_generic
from headmodel.makehuman.identity import make_identity
from headmodel.makehuman.motions import RotationMotion, UnitMotion


@pytest.fixture(scope="module")
def model():
    g = load_generic()
    truth, info = make_identity(np.random.default_rng(5), g)
    return build_expressions(truth, g, info)


def _fp(model, key, a):
    m = model.motions[key]
    return m.fp.position(trajectory_points(model, key, a))


def test_every_motion_passes_through_the_neutral(model):
    for key in model.motions:
        pts = trajectory_points(model, key, 0.0)
        for mesh, P in pts.items():
            np.testing.assert_array_equal(P, model.world0[mesh])


def test_feature_points_move_in_fap_units(model):
    """Linear and rigid motions: the feature point moves sign * a * FAPU along the FAP's axis."""
    for key, (_, _, axis, sign, spec) in MOTION_TABLE.items():
        m = model.motions[key]
        if isinstance(m, RotationMotion) and m.angle_per_unit is not None:
            continue                                    # eyeballs: angle = a * AU, tested below
        lo, hi = capture_range(key)
        p0 = m.fp.position(model.world0)
        for a in (hi / 3, hi, lo / 2):
            if a == 0:
                continue
            power = spec.get("power", 1.0) if a > 0 else 1.0
            amp = hi if a > 0 else lo
            want = sign * amp * m.fapu * (a / amp) ** power
            assert _fp(model, key, a)[axis] - p0[axis] == pytest.approx(want, abs=1e-6), key


def test_fapu_values_are_a_plausible_face(model):
    f = model.fapu
    assert 50 < f["ES0"] < 80 and 20 < f["ENS0"] < 60 and 10 < f["MNS0"] < 40 and 35 < f["MW0"] < 70
    assert 5 < f["IRISD0"] < 16


def test_jaw_moves_on_an_arc(model):
    a = capture_range("open_jaw")[1]
    p0, ph, p1 = (_fp(model, "open_jaw", x) for x in (0.0, a / 2, a))
    off_chord = np.linalg.norm(ph - (p0 + p1) / 2)
    assert off_chord > 0.3                               # mm: a rotation, not a straight line
    m = model.motions["open_jaw"]
    g = load_generic()
    lower = [mesh for mesh in m.weights if mesh != g.face]
    assert lower, "the lower teeth / tongue turn with the jaw"
    pts = trajectory_points(model, "open_jaw", a)
    for mesh in lower:                                   # rigidly
        P0, P1 = model.world0[mesh], pts[mesh]
        i = np.arange(0, len(P0), 7)
        np.testing.assert_allclose(np.linalg.norm(P1[i, None] - P1[None, i], axis=2),
                                   np.linalg.norm(P0[i, None] - P0[None, i], axis=2), atol=1e-9)
    assert p1[2] < p0[2] and p1[1] < p0[1]               # the chin goes down and back


def test_eyelid_slides_over_the_eyeball(model):
    m = model.motions["close_t_l_eyelid"]
    face = load_generic().face
    a = capture_range("close_t_l_eyelid")[1]
    P0, P1 = model.world0[face], trajectory_points(model, "close_t_l_eyelid", a)[face]
    moved = np.linalg.norm(P1 - P0, axis=1) > 1e-6
    assert moved.sum() > 10
    d0, d1 = (np.linalg.norm(P - m.pivot, axis=1) for P in (P0, P1))
    np.testing.assert_allclose(d1[moved], d0[moved], rtol=1e-9)     # on spheres about the eye centre
    ph = _fp(model, "close_t_l_eyelid", a / 2)
    p0, p1 = _fp(model, "close_t_l_eyelid", 0.0), _fp(model, "close_t_l_eyelid", a)
    assert np.linalg.norm(ph - (p0 + p1) / 2) > 0.3


def test_smile_accelerates(model):
    a = capture_range("raise_l_cornerlip")[1]
    y = [_fp(model, "raise_l_cornerlip", x)[1] for x in (0.0, a / 2, a)]
    assert (y[1] - y[0]) / (y[2] - y[0]) == pytest.approx(0.5 ** 1.5, rel=1e-6)


def test_eyeball_turns_rigidly_by_au(model):
    m = model.motions["yaw_l_eyeball"]
    eye = next(iter(m.weights))
    a = 30000.0
    P0, P1 = model.world0[eye], trajectory_points(model, "yaw_l_eyeball", a)[eye]
    v0, v1 = P0 - m.pivot, P1 - m.pivot
    np.testing.assert_allclose(np.linalg.norm(v1, axis=1), np.linalg.norm(v0, axis=1), rtol=1e-9)
    ang = np.arctan2(v1[:, 0], v1[:, 2]) - np.arctan2(v0[:, 0], v0[:, 2])
    front = np.abs(v0[:, 1]) < 0.3 * np.abs(v0).max()
    np.testing.assert_allclose(np.angle(np.exp(1j * ang[front])), a * 1e-5, atol=1e-9)
    pupil = _fp(model, "yaw_l_eyeball", a) - _fp(model, "yaw_l_eyeball", 0.0)
    assert pupil[0] > 0                                   # positive yaw looks to the face's left


def test_expression_is_the_sum_of_its_parts(model):
    joy = trajectory_points(model, "expression:joy", 63.0)
    total = {mesh: P.copy() for mesh, P in model.world0.items()}
    for motion, a_full, _power in model.motions["expression:joy"].parts:
        for mesh, d in motion.displacement(a_full, model.world0).items():
            total[mesh] += d
    for mesh in joy:
        np.testing.assert_allclose(joy[mesh], total[mesh], atol=1e-9)
    assert max(np.abs(joy[m] - model.world0[m]).max() for m in joy) > 2.0


def test_trajectory_scene_keeps_topology(model):
    sc = trajectory(model, "open_jaw", 500)
    for name, ifs in model.scene.meshes().items():
        assert sc.node(name).points.shape == ifs.points.shape
        np.testing.assert_array_equal(sc.node(name).face_index, ifs.face_index)
        np.testing.assert_allclose(sc.world_points(name), trajectory_points(model, "open_jaw", 500)[name], atol=1e-9)


def test_unit_motions_stay_local(model):
    """No unit motion moves any vertex far more than its feature point (the spread guard)."""
    for key, m in model.motions.items():
        if isinstance(m, UnitMotion):
            a = m.a_max
            pts = trajectory_points(model, key, a)
            peak = max(np.abs(pts[k] - model.world0[k]).max() for k in pts)
            fp = np.abs(m.fp.position(pts) - m.fp.position(model.world0))[m.axis]
            assert peak <= 4.0 * fp + 1e-9, key
