"""FaceDefTables export: ADT -> FDT -> ADT exact, PyVRML97 reads it, both forms animate alike."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from helpers.adt_cases import adts, hand_adt, small_scene
from hypothesis import given, settings
from hypothesis import strategies as st

from headmodel import adt as A
from headmodel.adt_eval import FAPValues, compile_adt
from headmodel.errors import InputError
from headmodel.fdt import FIELD_IDS, dumps_fdt, parse_fdt, read_fdt, write_fdt

SCENE = small_scene()
ADT_ = hand_adt()
TEXT = dumps_fdt(ADT_, SCENE)


def test_round_trip_restores_adt_and_scene():
    scene, adt = parse_fdt(TEXT, "m.fdt.wrl")
    assert adt == ADT_
    assert list(scene.names()) == list(SCENE.names())
    for name, mesh in SCENE.meshes().items():
        np.testing.assert_array_equal(scene.meshes()[name].points, mesh.points)
        np.testing.assert_array_equal(scene.meshes()[name].face_index, mesh.face_index)
    assert scene.title == SCENE.title and scene.info == SCENE.info


@settings(max_examples=60)
@given(adts())
def test_round_trip_random_adts(adt):
    _, back = parse_fdt(dumps_fdt(adt, small_scene()))
    assert back == adt


def test_layout_and_conventions():
    assert TEXT.startswith("#VRML V2.0 utf8\n")
    for proto in ("FDP", "FaceDefTables", "FaceDefMesh", "FaceDefTransform"):
        assert re.search(rf"^PROTO {proto} \[", TEXT, re.M)
    assert '"FAPU ES0 512 IRISD0 1024 ENS0 1024 MNS0 1024 MW0 2048"' in TEXT
    assert '"TEMPORAL expression joy"' in TEXT and '"onset: 0.4 ease_in_out"' in TEXT
    assert "FaceDefTables { fapID 1 highLevelSelect 10" in TEXT      # viseme aa
    assert "FaceDefTables { fapID 2 highLevelSelect 6" in TEXT       # expression surprise
    assert "fieldId 1\n        rotationDef 0 1 0 1" in TEXT
    assert "fieldId 3\n        translationDef 0 0 1" in TEXT and "fieldId 2\n        scaleDef 0.001 0 0" in TEXT
    assert FIELD_IDS == {"rotation": 1, "scale": 2, "translation": 3}
    # faceSceneGraph holds the scene; the tables USE its DEF names
    assert TEXT.index("faceSceneGraph [") < TEXT.index("DEF Face IndexedFaceSet") < TEXT.index("USE Face")


def test_pyvrml97_parses_and_sees_the_tables():
    from vrml.vrml97 import parser

    ok, tree, end = parser.buildParser().parse(TEXT)
    assert ok and end == len(TEXT)
    fdp = next(n for n in tree[1].children if type(n).__name__ == "FDP")
    tables = fdp.faceDefTables
    assert [t.fapID for t in tables] == [t.fap for t in ADT_.tables]
    mesh = tables[1].faceDefMesh[0]
    assert type(mesh).__name__ == "FaceDefMesh" and mesh.faceSceneGraphNode.DEF == "Face"
    assert list(mesh.intervalBorders) == [-1000, 0, 500, 1000] and list(mesh.coordIndex) == [1, 2]
    np.testing.assert_allclose(np.asarray(mesh.displacements), ADT_.tables[1].meshes[0].displacements.reshape(-1, 3),
                               rtol=1e-6)
    tr = tables[2].faceDefTransform[0]
    assert tr.faceSceneGraphNode.DEF == "LeftEyeX" and tr.fieldId == 1
    np.testing.assert_allclose(tr.rotationDef, [0, 1, 0, 1])
    assert [type(n).__name__ for n in fdp.faceSceneGraph] == ["WorldInfo", "Transform"]


def test_both_forms_animate_the_same():
    scene, adt = parse_fdt(TEXT)
    rng = np.random.default_rng(3)
    for _ in range(5):
        v = FAPValues(np.r_[0, 0, rng.uniform(-1500, 1500, 66)], [10, 13, rng.integers(64)], [1, 20, 6, 40])
        a = compile_adt(ADT_, SCENE).apply(SCENE, v)
        b = compile_adt(adt, scene).apply(scene, v)
        for name in SCENE.meshes():
            np.testing.assert_array_equal(a.world_points(name), b.world_points(name))


def test_neutral_values_live_in_the_scene_graph():
    adt = A.ADT(ADT_.fapu, [A.ParameterTable(48, "", [], [A.TransformTable("Head", "rotation", [1, 0, 0, 0.2])]),
                            A.ParameterTable(14, "", [], [A.TransformTable("Jaw", "translation", [0, -7, 1], [0, 0, 2])])])
    text = dumps_fdt(adt, SCENE)
    scene, back = parse_fdt(text)
    assert back == adt
    np.testing.assert_array_equal(scene.node("Head").rotation, [1, 0, 0, 0.2])
    np.testing.assert_array_equal(scene.node("Jaw").translation, [0, -7, 1])
    assert "rotationDef 1 0 0 1" in text and "translationDef 0 0 2" in text


def test_write_read_file_with_feature_points(tmp_path):
    path = tmp_path / "m.fdt.wrl"
    write_fdt(ADT_, SCENE, path, feature_points=np.arange(84 * 3.0).reshape(84, 3))
    assert "featurePointsCoord Coordinate { point [" in path.read_text()
    scene, adt = read_fdt(path)
    assert adt == ADT_
    assert [p.name for p in tmp_path.iterdir()] == ["m.fdt.wrl"]
    with pytest.raises(InputError, match="cannot read the FaceDefTables file"):
        read_fdt(tmp_path / "nope.wrl")


@pytest.mark.parametrize("old, new, message", [
    ('DEF HeadForgeADT WorldInfo', 'DEF OtherInfo WorldInfo', "no 'DEF HeadForgeADT WorldInfo'"),
    ('"FAPU ES0 512 ', '"FAPU ES0 -512 ', r"HeadForgeADT info: .*FAPU ES0 must be > 0"),
    ("fieldId 3", "fieldId 4", r"fieldId 4 \(expected 1 rotation, 2 scale, 3 translation\)"),
    ("rotationDef 0 1 0 1", "rotationDef 0 1 0 0", "rotationDef must be a nonzero axis with a nonzero angle rate"),
    ("coordIndex [ 1 2 ]", "coordIndex [ 1 2 5 ]", r"holds 6 displacements, expected 3 intervals x 3 vertices"),
    ("coordIndex [ 1 2 ]", "coordIndex [ 1 1 ]", "lists a vertex twice"),
    ("intervalBorders [ -1000 0 500 1000 ]", "intervalBorders [ -1000 5 500 1000 ]", "exactly one 0"),
    ("fapID 1 highLevelSelect 10", "fapID 1 highLevelSelect 15", r"highLevelSelect 15 is not a viseme id"),
    ("fapID 6 ", "fapID 70 ", "fapID 70 out of range"),
    ("faceSceneGraphNode USE LeftEyeX", "faceSceneGraphNode USE Face", "'Face' is not a Transform"),
    ("faceSceneGraphNode USE Face", "faceSceneGraphNode USE Lips", "no IndexedFaceSet DEF 'Lips'"),
    ("faceSceneGraphNode USE Face", "faceSceneGraphNode NULL", "must be 'USE name'"),
    ("fapID 23 ", "fapID 3 ", "second FaceDefTables for MIAP 3 open_jaw"),
    ("  faceDefTables [\n", "  faceDefTablez [\n", r"unexpected 'faceDefTablez' in FDP"),
])
def test_errors(old, new, message):
    assert old in TEXT
    with pytest.raises(InputError, match=message):
        parse_fdt(TEXT.replace(old, new, 1), "m.fdt.wrl")


def test_error_names_the_line():
    text = TEXT.replace("fieldId 3", "fieldId 4")
    line = text[:text.index("fieldId 4")].count("\n") + 1
    with pytest.raises(InputError, match=rf"^m.fdt.wrl:{line - 2}:\d+: "):
        parse_fdt(text, "m.fdt.wrl")


_PIECES = ["[", "]", "{", "}", "USE", "DEF", "Face", "1", "-1", "0.5", '"', "#", "\n", "FaceDefMesh", "fieldId",
           "NULL", "PROTO", "FDP", ",", "intervalBorders", "x"]


@settings(max_examples=150)
@given(st.lists(st.tuples(st.integers(0, len(TEXT)), st.integers(0, 20), st.sampled_from(_PIECES)), min_size=1,
                max_size=4))
def test_fuzz_mutations(edits):
    text = TEXT
    for pos, cut, piece in edits:
        text = text[:pos] + piece + text[pos + cut:]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            parse_fdt(text)
        except InputError:
            pass
