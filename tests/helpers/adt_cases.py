"""Small hand-made scenes and ADTs shared by test_adt, test_adt_eval and test_fdt, plus a
hypothesis strategy for random (valid) ADTs on the small scene."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from headmodel.adt import ADT, MeshTable, ParameterTable, TemporalBlock, TransformTable
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform

# FAPU chosen so the factors are simple: MNS = 1, MW = 2, ES = 0.5, ENS = 1, IRISD = 1
FAPU = {"ES0": 512.0, "IRISD0": 1024.0, "ENS0": 1024.0, "MNS0": 1024.0, "MW0": 2048.0}

DESIGN_EXAMPLE = """\
#AnimationDefinitionTables V1.0 utf8
FAPU ES0 69.2 IRISD0 11.9 ENS0 31.0 MNS0 22.4 MW0 51.3      # neutral-face distances, model units (mm)

MIAP 6 stretch_l_cornerlip
IndexedFaceSet: Face
interval borders: -1000 0 1000
displacements:
vertex 50 -1 0 0 1 0 0
vertex 51 -1 0 0 1 0 0

MIAP 23 yaw_l_eyeball
Transform: LeftEyeX rotation
neutral value: 0 -1 0 0                # axis x y z, angle in radians at amplitude 0
"""


def small_scene(n_face: int = 60) -> Scene:
    """Head { Shape Face (n_face points), LeftEyeX (center 10 0 0) { LeftEye },
    Jaw { Teeth }, Nose { NoseTip } } with distinct point coordinates."""
    face_pts = np.arange(3 * n_face, dtype=np.float64).reshape(-1, 3) * 0.5
    face = IndexedFaceSet("Face", face_pts, [3, 4], [0, 1, 2, 0, 2, 3, 4])
    eye = IndexedFaceSet("LeftEye", [[10.0, 0, 1], [11, 0, 0], [10, 1, 0]], [3], [0, 1, 2])
    teeth = IndexedFaceSet("Teeth", [[0.0, -1, 0], [1, -1, 0], [0, -1, 1]], [3], [0, 1, 2])
    tip = IndexedFaceSet("NoseTip", [[0.0, 0, 5], [1, 0, 5], [0, 1, 5]], [3], [0, 1, 2])
    return Scene([Transform("Head", [
        Shape("FaceShape", face),
        Transform("LeftEyeX", [Shape(None, eye)], center=[10.0, 0, 0]),
        Transform("Jaw", [Shape(None, teeth)], translation=[0.0, -5, 0]),
        Transform("Nose", [Shape(None, tip)]),
    ])], title="small head", info=["for tests"])


def hand_adt() -> ADT:
    """Tables whose results the tests compute by hand (see test_adt_eval)."""
    jaw = ParameterTable(3, "", [MeshTable("Face", [0, 100, 300], [0, 1],
                                           [[[0, -1, 0], [0, -2, 0]], [[0, -1, 0], [0, -1, 0]]])])
    corner = ParameterTable(6, "", [MeshTable("Face", [-1000, 0, 500, 1000], [1, 2], [
        [[1, 0, 0], [0.9, 0, 0], [1.5, 0, 4]],
        [[0.8, 0, 0], [0.7, 0, 0], [2, 0, 0]]])])
    yaw = ParameterTable(23, "", [], [TransformTable("LeftEyeX", "rotation", [0, 1, 0, 0])])
    pitch = ParameterTable(25, "", [], [TransformTable("LeftEyeX", "rotation", [1, 0, 0, 0])])
    thrust = ParameterTable(14, "", [], [TransformTable("Jaw", "translation", [0, -5, 0], [0, 0, 1])])
    nose = ParameterTable(61, "", [], [TransformTable("Nose", "scale", [1, 1, 1], [0.001, 0, 0])])
    aa = ParameterTable(1, "aa", [MeshTable("Face", [0, 63], [3], [[[0, 1, 0]]])])
    oh = ParameterTable(1, "oh", [MeshTable("Face", [0, 21, 63], [3], [[[1, 0, 0], [2, 0, 0]]])])
    joy = ParameterTable(2, "joy", [MeshTable("Face", [0, 63], [3], [[[0, 0, 1]]])])
    surprise = ParameterTable(2, "surprise", [MeshTable("Face", [0, 63], [3], [[[0, 0, 2]]])])
    temporal = [TemporalBlock("expression", "joy", [("onset", ["0.4", "ease_in_out"]), ("climax", ["0.9", "0"])]),
                TemporalBlock("blink", "", [("interval", ["3.8", "0.45"])])]
    return ADT(dict(FAPU), [jaw, corner, yaw, pitch, thrust, nose, aa, oh, joy, surprise], temporal)


# -- random valid ADTs on small_scene() ----------------------------------------------------
_FLOATS = st.one_of(st.floats(-10, 10, allow_nan=False, allow_subnormal=False),
                    st.sampled_from([0.0, -0.0, 1 / 3, 1e-300, 2.5e-7, 123456.789, -1e22]))


@st.composite
def borders(draw):
    neg = draw(st.lists(st.integers(-5000, -1), max_size=3, unique=True))
    pos = draw(st.lists(st.integers(1, 5000), max_size=3, unique=True))
    if not neg and not pos:
        pos = [draw(st.integers(1, 5000))]
    return sorted(neg) + [0] + sorted(pos)


@st.composite
def mesh_tables(draw, node="Face", n_points=60, small_values=False):
    b = draw(borders())
    verts = draw(st.lists(st.integers(0, n_points - 1), max_size=8, unique=True))
    k = len(b) - 1
    elems = st.floats(-3, 3, allow_nan=False, allow_subnormal=False) if small_values else _FLOATS
    d = draw(st.lists(elems, min_size=3 * k * len(verts), max_size=3 * k * len(verts)))
    return MeshTable(node, b, verts, np.array(d, dtype=np.float64).reshape(len(verts), k, 3))


_TRANSFORM_SLOTS = [("LeftEyeX", "rotation", [0.0, 1.0, 0.0, 0.0]), ("Jaw", "translation", [0.0, -5.0, 0.0]),
                    ("Nose", "scale", [1.0, 1.0, 1.0]), ("Head", "rotation", [0.0, 0.0, 1.0, 0.25])]
_AXES = [[0.0, 1.0, 0.0], [0.0, -2.0, 0.0], [1.0, 0.0, 0.0], [0.3, 0.4, 0.5]]


@st.composite
def adts(draw, small_values=False, with_temporal=True):
    """Random valid ADTs for small_scene(): unique tables, consistent Transform neutrals."""
    keys = draw(st.lists(st.one_of(st.tuples(st.integers(3, 68), st.just("")),
                                   st.tuples(st.just(1), st.sampled_from(["aa", "PP", "oh"])),
                                   st.tuples(st.just(2), st.sampled_from(["joy", "fear"]))),
                         max_size=5, unique=True))
    tables = []
    for fap, name in keys:
        meshes = [draw(mesh_tables("Face", 60, small_values))] if draw(st.booleans()) else []
        if draw(st.booleans()):
            meshes.append(draw(mesh_tables("Teeth", 3, small_values)))
        transforms = []
        for slot in draw(st.lists(st.integers(0, len(_TRANSFORM_SLOTS) - 1), max_size=2, unique=True)):
            node, field, neutral = _TRANSFORM_SLOTS[slot]
            if field == "rotation":
                if node == "Head":   # a non-zero neutral angle: every table keeps the neutral's axis
                    transforms.append(TransformTable(node, field, neutral))
                else:
                    transforms.append(TransformTable(node, field, draw(st.sampled_from(_AXES)) + [0.0]))
            else:
                direction = draw(st.lists(st.floats(-2, 2, allow_nan=False), min_size=3, max_size=3))
                transforms.append(TransformTable(node, field, neutral, direction))
        tables.append(ParameterTable(fap, name, meshes, transforms))
    temporal = []
    if with_temporal and draw(st.booleans()):
        temporal = [TemporalBlock("expression", "joy", [("onset", ["0.5", "linear"])]),
                    TemporalBlock("head", "", [("nod", ["0.3"]), ("turn", [])])]
    fapu = {k: draw(st.sampled_from([v, 69.2, 11.9, 1e-3])) for k, v in FAPU.items()}
    return ADT(fapu, tables, temporal)
