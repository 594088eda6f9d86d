"""The ADT synthesizer: captures of a small head-like scene in, tables out, played back."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adt_synthesis.intervals import (best_piecewise_error, choose_borders, evaluate_piecewise,
                                     fit_displacements, interval_weights)
from adt_synthesis.synthesizer import Capture, SynthesisSettings, synthesize_adt
from headmodel.adt import ADT
from headmodel.adt_eval import compile_adt, fap_values
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform

FAPU = {"ES0": 64.0, "IRISD0": 12.0, "ENS0": 36.0, "MNS0": 20.0, "MW0": 50.0}
EYE_C = np.array([32.0, 30.0, 60.0])
JAW_C = np.array([0.0, -5.0, 20.0])


def _grid(n, z, y0):
    x, y = np.meshgrid(np.linspace(-40, 40, n), np.linspace(y0, y0 + 60, n))
    V = np.stack([x.ravel(), y.ravel(), np.full(n * n, z)], axis=1)
    F = [[i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j]
         for i in range(n - 1) for j in range(n - 1)]
    return V, np.array(F)


def _scene():
    V, F = _grid(6, 80.0, -40.0)
    face = IndexedFaceSet("Face", V, np.full(len(F), 4), F.ravel())
    rng = np.random.default_rng(3)
    eye = IndexedFaceSet("LeftEye", EYE_C + rng.normal(size=(12, 3)) * 5, [3] * 4,
                         [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11])
    teeth = IndexedFaceSet("LowerTeeth", JAW_C + [0, -20, 50] + rng.normal(size=(6, 3)) * 3, [3, 3],
                           [0, 1, 2, 3, 4, 5])
    eye_y = Transform("LeftEyeY", [Shape(None, eye)], center=EYE_C)
    eye_x = Transform("LeftEyeX", [eye_y], center=EYE_C)
    jaw = Transform("Jaw", [Shape(None, teeth)], center=JAW_C)
    head = Transform("HeadX", [Shape(None, face), eye_x, jaw], center=[0, -60, 0])
    return Scene([head])


def _rotated(points, center, rotvec):
    return (points - center) @ Rotation.from_rotvec(rotvec).as_matrix().T + center


def test_interval_weights_follow_the_design_rule():
    b = [-1000, 0, 500, 1000]
    W = interval_weights([600, -300, -1500, 1500, 0], b)
    assert np.allclose(W, [[0, 500, 100], [300, 0, 0], [1500, 0, 0], [0, 500, 1000], [0, 0, 0]])


def test_three_captures_of_a_nonlinear_motion_are_reproduced_exactly():
    F = np.array([300.0, 600.0, 1000.0])
    motion = np.stack([np.stack([f ** 1.5 / 1000, np.sin(f / 500), 0.01 * f]) for f in F])[:, None, :]
    for placement in ("captures", "curved"):
        b = choose_borders(F, bidirectional=False, placement=placement)
        assert b[0] == 0 and b[-1] == 1000 and len(b) == 4
        D = fit_displacements(F, motion, b, 0.05)
        assert np.abs(evaluate_piecewise(F, b, D, 0.05) - motion).max() < 1e-12
    assert choose_borders(F, bidirectional=False, placement="captures").tolist() == [0, 300, 600, 1000]


def test_one_capture_of_a_bidirectional_fap_is_linear_through_zero():
    b = choose_borders([400], bidirectional=True)
    assert b.tolist() == [-400, 0, 400]
    D = fit_displacements([400], np.array([[[2.0, 0, 0]]]), b, 1.0)
    assert np.allclose(evaluate_piecewise([-200, 200, 800], b, D, 1.0)[:, 0, 0], [-1, 1, 4])


def test_more_captures_than_intervals_are_fitted_by_least_squares():
    F = np.arange(100.0, 1001.0, 100.0)           # 10 captures, 3 intervals
    motion = (F ** 2 / 1e4)[:, None, None] * np.array([1.0, 0, 0])
    b = choose_borders(F, bidirectional=False, max_intervals=3)
    assert len(b) == 4 and b[-1] == 1000
    err = best_piecewise_error(F, motion, b, 1.0)
    line = best_piecewise_error(F, motion, [0, 1000], 1.0)
    # linear interpolation of x^2/1e4 with a 333-wide step errs by at most 2.8 mm; one interval ~25
    assert err.max() < 2.8 and line.max() > 10 * err.mean()


def test_synthesizer_writes_vertices_for_flexible_and_transforms_for_rigid_motion():
    scene = _scene()
    face = scene.node("Face").points
    eye = scene.node("LeftEye").points
    teeth = scene.node("LowerTeeth").points
    chin = face[:, 1] < -20
    caps = []
    for a in (200.0, 500.0, 1000.0):               # open_jaw, MNS: nonlinear chin motion
        f = face.copy()
        f[chin] += [0, -0.004 * a - 1e-6 * a * a, 0.001 * a]
        rate = 2e-4                                 # rad per FAP unit of the jaw
        caps.append(Capture(3, "open_jaw", a, {"Face": f, "LowerTeeth": _rotated(teeth, JAW_C, [rate * a, 0, 0])}))
    for a in (-40000.0, 60000.0):                  # yaw_l_eyeball, AU: rigid about the eye centre
        caps.append(Capture(23, "yaw_l_eyeball", a, {"LeftEye": _rotated(eye, EYE_C, [0, 1e-5 * a, 0])}))
    adt = synthesize_adt(scene, caps, FAPU)
    jaw, yaw = adt.table("open_jaw"), adt.table("yaw_l_eyeball")
    assert [m.node for m in jaw.meshes] == ["Face"] and [t.node for t in jaw.transforms] == ["Jaw"]
    assert set(jaw.meshes[0].vertices.tolist()) == set(np.flatnonzero(chin).tolist())
    # borders from 0 to the largest capture, the inner two between the captures (placed for
    # the curved chin motion), one interval per capture
    b = jaw.meshes[0].borders
    assert b[0] == 0 and b[-1] == 1000 and len(b) == 4 and 200 < b[1] < 500 < b[2] < 1000
    assert not yaw.meshes and yaw.transforms[0].node == "LeftEyeY"
    assert yaw.transforms[0].direction is None              # AU: rate exactly 1
    assert np.isclose(jaw.transforms[0].rate, 2e-4 / (20.0 / 1024))
    # played back through the ADT engine, every capture comes back
    compiled = compile_adt(adt, scene)
    for c in caps:
        posed = compiled.apply(scene, fap_values({c.fap: c.amplitude}))
        for node, pts in c.points.items():
            assert np.abs(posed.world_points(node) - pts).max() < 1e-6, (c.name, c.amplitude, node)


def test_threshold_leaves_still_vertices_out_and_amplitude_zero_is_refused():
    scene = _scene()
    face = scene.node("Face").points.copy()
    face[0] += [0, 0, 0.005]                        # below 0.01 mm
    face[1] += [0, 0, 0.5]
    adt = synthesize_adt(scene, [Capture(17, "push_t_lip", 300.0, {"Face": face})], FAPU)
    assert adt.table("push_t_lip").meshes[0].vertices.tolist() == [1]
    with pytest.raises(ValueError, match="amplitude 0"):
        synthesize_adt(scene, [Capture(17, "push_t_lip", 0.0, {"Face": face})], FAPU)


def test_expression_captures_become_fap2_tables():
    scene = _scene()
    face = scene.node("Face").points
    caps = [Capture(2, "joy", i, {"Face": face + [0, 0.02 * i, 0]}) for i in (21.0, 42.0, 63.0)]
    adt = synthesize_adt(scene, caps, FAPU, SynthesisSettings(rigid_nodes=()))
    t = adt.table("joy")
    b = t.meshes[0].borders
    assert t.fap == 2 and b[0] == 0 and b[-1] == 63 and len(b) == 4 and 0 < b[1] < 42 <= b[2] < 63
    posed = compile_adt(adt, scene).apply(scene, fap_values(expression=(1, 42, 0, 0)))
    assert np.allclose(posed.world_points("Face"), face + [0, 0.84, 0])
    assert isinstance(adt, ADT)


def test_a_rigid_part_moves_its_own_transform_not_the_head():
    """The teeth translating rigidly inside a still head are vertex motion of the teeth:
    only a Transform whose whole content moves that way may take the table."""
    scene = _scene()
    teeth = scene.node("LowerTeeth").points
    caps = [Capture(14, "thrust_jaw", a, {"LowerTeeth": teeth + [0, 0, 0.01 * a]}) for a in (100.0, 200.0)]
    t = synthesize_adt(scene, caps, FAPU).table("thrust_jaw")
    assert [x.node for x in t.transforms] == ["Jaw"]          # Jaw carries only the teeth
    face = scene.node("Face").points
    caps = [Capture(17, "push_t_lip", a, {"Face": face + [0, 0, 0.01 * a]}) for a in (100.0, 200.0)]
    t = synthesize_adt(scene, caps, FAPU).table("push_t_lip")
    assert not t.transforms and [m.node for m in t.meshes] == ["Face"]   # HeadX carries eyes too
