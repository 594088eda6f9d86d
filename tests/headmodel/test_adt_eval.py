"""ADT evaluation: hand-computed cases, compiled == reference, high-level FAPs, FAP values."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.adt_cases import adts, hand_adt, small_scene
from hypothesis import given
from hypothesis import strategies as st

from headmodel.adt import ADT, MeshTable, ParameterTable, TransformTable
from headmodel.adt_eval import (FAPValues, compile_adt, evaluate_reference, fap_values,
                                interval_lengths)
from headmodel.errors import InputError
from headmodel.geometry import axis_angle_matrix

SCENE = small_scene()
ADT_ = hand_adt()
COMPILED = compile_adt(ADT_, SCENE, dtype=np.float64)   # exact values for hand-made cases
P = SCENE.meshes()["Face"].points


def moved(values, vertex, mesh="Face"):
    """Displacement of one vertex, by the compiled path and by the reference (must agree)."""
    got = COMPILED.deform(values)[mesh][vertex] - SCENE.meshes()[mesh].points[vertex]
    ref = evaluate_reference(ADT_, SCENE, values).meshes()[mesh].points[vertex] - SCENE.meshes()[mesh].points[vertex]
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    return got


@pytest.mark.parametrize("F, expected", [
    (0, [0, 0, 0]), (50, [0, -50, 0]), (100, [0, -100, 0]),     # inside, on the first border
    (200, [0, -300, 0]), (300, [0, -500, 0]),                     # between, on the last border
    (400, [0, -700, 0]),                                          # past the end: the last slope goes on
    (-50, [0, 0, 0]),                                             # no interval below 0: no motion
])
def test_one_sided_table_by_hand(F, expected):
    # open_jaw, MNS = 1024/1024 = 1; borders 0 100 300; vertex 0 moves (0,-1,0) then (0,-2,0) per unit
    np.testing.assert_allclose(moved({"open_jaw": F}, 0), expected, atol=1e-12)


@pytest.mark.parametrize("F, v1, v2", [
    (600, [1200, 0, 800], [2 * (500 * 0.7 + 100 * 2), 0, 0]),   # the worked example, MW = 2
    (500, [900, 0, 0], [700, 0, 0]),                            # on an inner border
    (1200, [3000, 0, 5600], [2 * (350 + 700 * 2), 0, 0]),        # past the upper end
    (-200, [400, 0, 0], [320, 0, 0]),                           # negative side: D per unit of |F|
    (-1000, [2000, 0, 0], [1600, 0, 0]),                        # on the lower end
    (-1500, [3000, 0, 0], [2400, 0, 0]),                        # past the lower end
])
def test_two_sided_table_by_hand(F, v1, v2):
    np.testing.assert_allclose(moved({6: F}, 1), v1, atol=1e-9)
    np.testing.assert_allclose(moved({6: F}, 2), v2, atol=1e-9)


def test_tables_superpose_on_a_shared_vertex():
    # vertex 1: open_jaw 200 -> 100*(0,-1,0) + 100*(0,-1,0); stretch 600 -> (1200, 0, 800)
    np.testing.assert_allclose(moved({"open_jaw": 200, "stretch_l_cornerlip": 600}, 1), [1200, -200, 800], atol=1e-9)
    np.testing.assert_allclose(moved({"open_jaw": 200, "stretch_l_cornerlip": 600}, 0), [0, -300, 0], atol=1e-9)
    untouched = COMPILED.deform({3: 200, 6: 600})["Face"][10:]
    np.testing.assert_array_equal(untouched, P[10:])


def test_interval_lengths_rule():
    b = np.array([-1000, 0, 500, 1000])
    np.testing.assert_array_equal(interval_lengths(b, 600), [0, 500, 100])
    np.testing.assert_array_equal(interval_lengths(b, 1200), [0, 500, 700])
    np.testing.assert_array_equal(interval_lengths(b, -1500), [1500, 0, 0])
    np.testing.assert_array_equal(interval_lengths(np.array([-300, -100, 0]), -200), [100, 100])
    np.testing.assert_array_equal(interval_lengths(np.array([-300, -100, 0]), 50), [0, 0])


def test_rotation_about_an_off_origin_centre():
    # yaw_l_eyeball: AU = 1e-5 rad; F = (pi/2)/1e-5 turns LeftEyeX (center 10 0 0) a quarter about +y
    F = (np.pi / 2) / 1e-5
    fields = COMPILED.transform_fields({"yaw_l_eyeball": F})
    np.testing.assert_allclose(fields["LeftEyeX"]["rotation"], [0, 1, 0, np.pi / 2], atol=1e-15)
    for posed in (COMPILED.apply(SCENE, {23: F}), evaluate_reference(ADT_, SCENE, {23: F})):
        world = posed.world_points("LeftEye")
        # local (10,0,1) is 1 along +z from the centre: a quarter turn about +y takes +z to +x
        np.testing.assert_allclose(world[0], [11, 0, 0], atol=1e-12)
        np.testing.assert_allclose(world[1], [10, 0, -1], atol=1e-12)
    assert SCENE.node("LeftEyeX").rotation[3] == 0.0  # the input scene is untouched


def test_rotations_on_one_field_compose():
    a1, a2 = 0.3, -0.2
    fields = COMPILED.transform_fields({23: a1 / 1e-5, 25: a2 / 1e-5})["LeftEyeX"]["rotation"]
    want = axis_angle_matrix([0, 1, 0], a1) @ axis_angle_matrix([1, 0, 0], a2)
    np.testing.assert_allclose(axis_angle_matrix(fields[:3], fields[3]), want, atol=1e-12)
    ref = evaluate_reference(ADT_, SCENE, {23: a1 / 1e-5, 25: a2 / 1e-5}).node("LeftEyeX").rotation
    np.testing.assert_allclose(axis_angle_matrix(ref[:3], ref[3]), want, atol=1e-12)
    # two tables about the same axis just add their angles, written about that axis
    same = ADT(ADT_.fapu, [ParameterTable(23, "", [], [TransformTable("Head", "rotation", [0, 0, 2, 0.1])]),
                           ParameterTable(24, "", [], [TransformTable("Head", "rotation", [0, 0, -1, -0.1])])])
    rot = compile_adt(same, SCENE).transform_fields({23: 1000, 24: 3000})["Head"]["rotation"]
    np.testing.assert_allclose(rot, [0, 0, 2, 0.1 + 0.01 - 0.03], atol=1e-15)


def test_translation_and_scale():
    fields = COMPILED.transform_fields({"thrust_jaw": 100, "stretch_l_nose": 200})
    np.testing.assert_allclose(fields["Jaw"]["translation"], [0, -5, 100])     # MNS = 1
    np.testing.assert_allclose(fields["Nose"]["scale"], [1.2, 1, 1])           # no FAPU for scale
    posed = COMPILED.apply(SCENE, {14: 100, 61: 200})
    np.testing.assert_allclose(posed.world_points("Teeth")[0], [0, -6, 100])
    np.testing.assert_allclose(posed.world_points("NoseTip")[1], [1.2, 0, 5])
    neutral = COMPILED.transform_fields({})
    np.testing.assert_array_equal(neutral["Jaw"]["translation"], [0, -5, 0])


def test_viseme_blend():
    # select1 aa (id 10) at amplitude blend, select2 oh (id 13) at 63 - blend
    got = moved(FAPValues(viseme=[10, 13, 21]), 3)
    # aa: borders 0 63, D (0,1,0): 21 -> (0,21,0); oh: borders 0 21 63, D (1,0,0),(2,0,0): 42 -> 21 + 2*21
    np.testing.assert_allclose(got, [63, 21, 0], atol=1e-12)
    np.testing.assert_allclose(moved(FAPValues(viseme=[10, 13, 63]), 3), [0, 63, 0], atol=1e-12)
    np.testing.assert_allclose(moved(FAPValues(viseme=[10, 13, 0]), 3), [105, 0, 0], atol=1e-12)
    np.testing.assert_allclose(moved(fap_values(viseme="aa"), 3), [0, 63, 0], atol=1e-12)
    np.testing.assert_allclose(moved(fap_values(viseme_select1="PP", viseme_blend=63), 3), [0, 0, 0])


def test_expression_pair():
    np.testing.assert_allclose(moved(FAPValues(expression=[1, 10, 6, 20]), 3), [0, 0, 10 + 40], atol=1e-12)
    np.testing.assert_allclose(moved(fap_values(joy=10, surprise=20), 3), [0, 0, 50], atol=1e-12)
    np.testing.assert_allclose(moved(FAPValues(expression=[1, 10, 1, 20]), 3), [0, 0, 30], atol=1e-12)
    np.testing.assert_allclose(moved(fap_values(expression=("anger", 63)), 3), [0, 0, 0])


def test_fap_values_helper():
    fv = fap_values({"open_jaw": 512, 6: -100, "7": 3, "joy": 63}, viseme=("aa", "oh", 32))
    assert fv.low[2] == 512 and fv.low[5] == -100 and fv.low[6] == 3
    assert fv.expression.tolist() == [1, 63, 0, 0] and fv.viseme.tolist() == [10, 13, 32]
    assert fap_values(expression_select2="fear", expression_intensity2="7").expression.tolist() == [0, 0, 4, 7]
    for bad, msg in [({"jaw_open": 1}, "unknown FAP 'jaw_open'"), ({3: "x"}, "3: expected a number"),
                     ({"open_jaw": float("inf")}, "must be finite"), ({1: 5}, "FAP 1 is set through"),
                     ({"viseme_select1": "zz"}, "unknown viseme")]:
        with pytest.raises(InputError, match=msg):
            fap_values(bad)
    a = np.zeros(69)
    a[3] = 40.0
    np.testing.assert_array_equal(COMPILED.deform(a)["Face"], COMPILED.deform({"open_jaw": 40})["Face"])
    low = np.full(68, np.nan)
    low[2] = 40.0
    np.testing.assert_array_equal(COMPILED.deform(FAPValues(low))["Face"], COMPILED.deform({3: 40})["Face"])


def test_evaluate_batch_matches_deform():
    rng = np.random.default_rng(1)
    low = rng.uniform(-1200, 1200, size=(37, 68))
    vis = np.stack([rng.integers(0, 15, 37), rng.integers(0, 15, 37), rng.integers(0, 64, 37)], 1)
    exp = np.stack([rng.integers(0, 7, 37), rng.integers(0, 64, 37), rng.integers(0, 7, 37), rng.integers(0, 64, 37)], 1)
    batch = COMPILED.evaluate_batch(low, vis, exp)["Face"]
    assert batch.shape == (37, len(P), 3)
    for i in (0, 16, 36):
        np.testing.assert_allclose(batch[i], COMPILED.deform(FAPValues(low[i], vis[i], exp[i]))["Face"],
                                   rtol=1e-13, atol=1e-12)


def test_compiled_matrix_layout_and_memory():
    b = COMPILED.matrices["Face"].tocsr()
    assert b.format == "csr" and b.shape == (3 * len(P), COMPILED.n_columns)
    assert COMPILED.mesh_names == ("Face",) and COMPILED.nbytes > 0
    # column of open_jaw's second interval: vertex 0 (0,-2,0) and vertex 1 (0,-1,0), times MNS = 1
    col = b[:, 1].toarray().ravel()
    assert col[1] == -2 and col[4] == -1 and np.count_nonzero(col) == 2


def _rot(r):
    return axis_angle_matrix(r[:3], r[3])


@given(adts(small_values=True, with_temporal=False), st.lists(st.floats(-6000, 6000), min_size=66, max_size=66),
       st.tuples(st.integers(0, 14), st.integers(0, 14), st.integers(0, 63)),
       st.tuples(st.integers(0, 6), st.integers(0, 63), st.integers(0, 6), st.integers(0, 63)))
def test_compiled_equals_reference(adt, low, vis, exp):
    scene = small_scene()
    values = FAPValues(np.r_[0.0, 0.0, low], vis, exp)
    ref = evaluate_reference(adt, scene, values)
    compiled = compile_adt(adt, scene, dtype=np.float64)
    got = compiled.apply(scene, values)
    fast = compile_adt(adt, scene).deform(values)           # float32 blocks
    w = np.abs(compiled.weights(values))
    for name, mesh in ref.meshes().items():
        np.testing.assert_allclose(got.meshes()[name].points, mesh.points, rtol=1e-9, atol=1e-6)
        if name in fast:
            # float32: entries and weights round to 6e-8 relative and a float32 sum of n terms
            # errs by at most n * 6e-8 of the sum of |terms|; n <= 200 columns here
            bound = (abs(compiled.matrices[name].tocsr()) @ w).reshape(-1, 3)
            assert np.all(np.abs(fast[name] - mesh.points) <= 2e-5 * bound + 1e-9)
    for node, fields in compiled.transform_fields(values).items():
        r = ref.node(node)
        for field, value in fields.items():
            if field == "rotation":
                np.testing.assert_allclose(_rot(value), _rot(r.rotation), atol=1e-9)
            else:
                np.testing.assert_allclose(value, getattr(r, field), rtol=1e-12, atol=1e-9)


def test_compile_validates():
    bad = ADT(ADT_.fapu, [ParameterTable(3, "", [MeshTable("Face", [0, 1], [999], [[[1, 0, 0]]])])])
    with pytest.raises(InputError, match="MIAP 3 open_jaw: IndexedFaceSet 'Face' has 60 points"):
        compile_adt(bad, SCENE)


def test_rotation_rate_scales_the_angle_and_round_trips():
    """A rotation with 'direction: r' turns r times as fast: how a distance-unit FAP
    (open_jaw, MNS) drives the Jaw Transform; the text and FaceDefTables forms agree."""
    from headmodel import adt as adt_mod
    from headmodel.adt import ADT, ParameterTable, TransformTable
    from headmodel.adt_eval import compile_adt, fap_values
    from headmodel.fdt import dumps_fdt, parse_fdt
    from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform

    ifs = IndexedFaceSet("Chin", [[0, -10, 5], [1, -10, 5], [0, -11, 5]], [3], [0, 1, 2])
    jaw = Transform("Jaw", [Shape(None, ifs)], center=[0, 0, -5])
    scene = Scene([jaw])
    fapu = {"ES0": 60.0, "IRISD0": 11.0, "ENS0": 35.0, "MNS0": 20.48, "MW0": 50.0}
    rate = 0.02
    table = ParameterTable(3, "", [], [TransformTable("Jaw", "rotation", [1, 0, 0, 0], [rate])])
    adt = ADT(fapu, [table])
    assert adt_mod.parse(adt_mod.dumps(adt)) == adt
    rot = compile_adt(adt, scene).transform_fields(fap_values({"open_jaw": 512}))["Jaw"]["rotation"]
    assert np.allclose(rot, [1, 0, 0, rate * 512 * 20.48 / 1024])   # 0.2048 rad
    _, back = parse_fdt(dumps_fdt(adt, scene))
    assert back == adt
