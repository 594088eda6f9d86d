"""VRML 97 reader and writer: round trips, other tools' styles, errors with line:column, fuzzing."""

from __future__ import annotations

import gzip
import re
import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from headmodel.errors import InputError
from headmodel.formats import vrml97
from headmodel.formats._vrml_parser import MAX_DEPTH
from headmodel.scenegraph import Appearance, Group, IndexedFaceSet, Scene, Shape, Transform

H = "#VRML V2.0 utf8\n"


def tiny_scene() -> Scene:
    """Head > (FaceShape: a quad + a triangle, textured with its own index, coloured; Jaw > Teeth)."""
    face = IndexedFaceSet("Face", [[0, 0, 0], [10.123456789, 0, 0], [10, 10, 0], [0, 10, 0], [5, 15, 1e-3]],
                          [4, 3], [0, 1, 2, 3, 3, 2, 4], tex_points=[[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.25]],
                          tex_index=[0, 1, 2, 3, 3, 2, 4], colors=np.linspace(0, 1, 15).reshape(5, 3),
                          crease_angle=1.2, solid=False)
    teeth = IndexedFaceSet("Teeth", [[1, -2, 3], [4, -5, 6], [7, -8, 9.5]], [3], [2, 1, 0])
    jaw = Transform("Jaw", [Shape("TeethShape", teeth)], rotation=[1, 0, 0, 0.3], center=[0, -30, 10])
    head = Transform("Head", [Shape("FaceShape", face, Appearance(diffuse_color=(0.9, 0.7, 0.6),
                                                                  texture_url="face.png")), jaw],
                     translation=[0, 1700, 0], scale=[1, 1.1, 1])
    return Scene([head], info=["made by a test"], title="tiny")


def parse(text: str) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vrml97.VRMLWarning)
        return vrml97.parse(text)


def err(text: str) -> InputError:
    with pytest.raises(InputError) as e, warnings.catch_warnings():
        warnings.simplefilter("ignore", vrml97.VRMLWarning)
        vrml97.parse(text, path="x.wrl")
    return e.value


# -- round trips ----------------------------------------------------------------------------
def test_round_trip_is_exact(tmp_path):
    scene = tiny_scene()
    vrml97.write(scene, tmp_path / "m.wrl")
    back = vrml97.read(tmp_path / "m.wrl")
    assert list(back.names()) == list(scene.names())
    assert back.title == "tiny" and back.info == ["made by a test"]
    for name, g in scene.meshes().items():
        h = back.node(name)
        np.testing.assert_array_equal(h.points, g.points)
        np.testing.assert_array_equal(h.face_sizes, g.face_sizes)
        np.testing.assert_array_equal(h.face_index, g.face_index)
        assert (h.solid, h.crease_angle, h.ccw) == (g.solid, g.crease_angle, g.ccw)
        for attr in ("tex_points", "tex_index", "colors"):
            a, b = getattr(g, attr), getattr(h, attr)
            assert (a is None) == (b is None) and (a is None or np.array_equal(a, b))
        np.testing.assert_allclose(back.world_matrix(name), scene.world_matrix(name), atol=1e-12)
    app = back.node("FaceShape").appearance
    assert app.texture_url == "face.png" and app.diffuse_color == (0.9, 0.7, 0.6)


def test_digits_round_trip_within_a_micrometre():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-300, 300, (50, 3))
    g = IndexedFaceSet("Face", pts, [3] * 16, rng.integers(0, 50, 48))
    back = vrml97.parse(vrml97.dumps(Scene([Shape(None, g)]), digits=9)).node("Face")
    assert np.abs(back.points - pts).max() < 1e-6


def test_only_non_default_transform_fields_are_written():
    text = vrml97.dumps(tiny_scene())
    jaw = text[text.index("DEF Jaw"):]
    assert re.search(r"rotation 1 0 0 0\.3", jaw) and "center 0 -30 10" in jaw
    head = text[text.index("DEF Head"):text.index("children")]
    assert "translation 0 1700 0" in head and "scale 1 1.1 1" in head
    assert "rotation" not in head and "center" not in head and "scaleOrientation" not in text
    assert "solid FALSE" in text and "creaseAngle 1.2" in text


def test_shared_nodes_are_written_with_use_and_read_back_shared():
    scene = tiny_scene()
    face = scene.node("Face")
    scene.roots.append(Transform("Copy", [Shape(None, face)], translation=[100, 0, 0]))
    text = vrml97.dumps(scene)
    assert text.count("DEF Face IndexedFaceSet") == 1 and "geometry USE Face" in text
    back = vrml97.parse(text)
    shapes = [s for s, _ in back.shapes() if s.geometry.name == "Face"]
    assert len(shapes) == 2 and shapes[0].geometry is shapes[1].geometry


def test_extra_text_is_appended_and_its_protos_stay_out_of_the_scene():
    extra = ("PROTO FaceDefMesh [ field SFNode faceSceneGraphNode NULL field MFInt32 intervalBorders [] ]"
             " { Group {} }\nFaceDefMesh { faceSceneGraphNode USE Face intervalBorders [ -1000 0 1000 ] }\n")
    text = vrml97.dumps(tiny_scene(), extra)
    assert text.endswith(extra)
    with pytest.warns(vrml97.VRMLWarning) as rec:
        back = vrml97.parse(text)
    assert [re.sub(r":\d+:", ":N:", str(w.message)) for w in rec] == [
        "<string>:N:1: PROTO FaceDefMesh declaration skipped", "<string>:N:1: instance of PROTO FaceDefMesh skipped"]
    assert list(back.names()) == list(tiny_scene().names())


def test_write_is_atomic_and_accepts_both_argument_orders(tmp_path):
    vrml97.write(tmp_path / "a.wrl", tiny_scene())
    vrml97.write(tiny_scene(), tmp_path / "b.wrz")
    assert gzip.decompress((tmp_path / "b.wrz").read_bytes()).decode() == (tmp_path / "a.wrl").read_text()
    assert vrml97.read(tmp_path / "b.wrz").node("Face").n_points == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.wrl", "b.wrz"]


def test_bad_def_names_and_broken_meshes_are_refused():
    with pytest.raises(InputError, match="cannot write DEF name '2 eyes'"):
        vrml97.dumps(Scene([Group("2 eyes")]))
    bad = IndexedFaceSet("F", np.zeros((3, 3)), [3], [0, 1, 5])
    with pytest.raises(ValueError, match="out of range"):
        vrml97.dumps(Scene([Shape(None, bad)]))


def test_read_mesh_flattens_to_world_coordinates(tmp_path):
    scene = tiny_scene()
    vrml97.write(scene, tmp_path / "m.wrl")
    mesh = vrml97.read_mesh(tmp_path / "m.wrl")
    want = np.concatenate([scene.world_points("Face"), scene.world_points("Teeth")])
    np.testing.assert_allclose(mesh.points, want, atol=1e-9)
    assert mesh.n_faces == 3 + 1 and mesh.colors is None and mesh.tex_points is None
    assert mesh.texture == str(tmp_path / "face.png")


# -- what other tools write -------------------------------------------------------------------
def test_other_tools_styles():
    s = parse(H + """# exported by SomeTool 3.1
DEF Root Transform { translation 0, 0, 5, children
  Shape { geometry DEF Poly IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0, -1 1 0, ] }
      coordIndex [ 0, 1, 2, 3, 4 ]   # pentagon, no final -1
  } } }
Shape { geometry IndexedFaceSet { coord Coordinate { point 7 8 9 } coordIndex [ 0 0 0 ] } }
""")
    g = s.node("Poly")
    assert list(g.face_sizes) == [5] and list(g.face_index) == [0, 1, 2, 3, 4]
    assert (g.solid, g.crease_angle, g.ccw) == (True, 0.0, True)  # VRML 97 defaults
    np.testing.assert_array_equal(s.node("Root").translation, [0, 0, 5])
    assert s.meshes()["mesh1"].points.tolist() == [[7, 8, 9]]


def test_protos_unknown_nodes_and_routes_are_skipped_with_line_numbers():
    text = H + """PROTO Eye [ field SFVec3f c 0 0 0  field MFString s [ "]" "}" ] ] {
  Transform { translation IS c children [ Shape { geometry Sphere { radius 1 } } ] } }
EXTERNPROTO Hair [ field SFInt32 n ] [ "hair.wrl#Hair" "urn:x" ]
Viewpoint { position 0 0 10 description "a { brace ] in a string" }
DEF L DirectionalLight { direction 0 0 -1 }
Eye { c 1 2 3 }
DEF T Transform { children [ USE L Hair { n 2 } Shape { geometry Box { size 1 1 1 } } ] }
ROUTE T.translation TO T.set_translation
"""
    with pytest.warns(vrml97.VRMLWarning) as rec:
        s = vrml97.parse(text, path="p.wrl")
    msgs = [str(w.message) for w in rec]
    for expected in ("p.wrl:2:1: PROTO Eye declaration skipped", "p.wrl:4:1: EXTERNPROTO Hair declaration skipped",
                     "p.wrl:5:1: unknown node Viewpoint skipped", "p.wrl:6:7: unknown node DirectionalLight",
                     "p.wrl:7:1: instance of PROTO Eye skipped", "p.wrl:8:36: instance of PROTO Hair",
                     "p.wrl:8:66: unknown node Box", "p.wrl:9:1: ROUTE skipped"):
        assert any(m.startswith(expected) for m in msgs), (expected, msgs)
    assert list(s.names()) == ["T"] and s.node("T").children == []


def test_use_shares_coordinates_and_grouping_nodes_hold_their_children():
    s = parse(H + """Switch { whichChoice 0 choice [
  DEF A Anchor { url "http://x" children [ Shape { geometry DEF F1 IndexedFaceSet {
     coord DEF C Coordinate { point [0 0 0 1 0 0 0 1 0] } coordIndex [0 1 2 -1] } } ] }
  Collision { collide FALSE proxy Shape { geometry IndexedFaceSet {} } children
     Billboard { children Shape { geometry DEF F2 IndexedFaceSet { coord USE C coordIndex [2 1 0] } } } } ] }
""")
    f1, f2 = s.node("F1"), s.node("F2")
    assert np.shares_memory(f1.points, f2.points) and list(f2.face_index) == [2, 1, 0]
    assert isinstance(s.node("A"), Group) and len(s.shapes()) == 2


def test_colours_texture_and_odd_numbers():
    s = parse(H + """Shape { appearance Appearance { texture ImageTexture { url [ "skin.jpg" "alt.png" ] } }
 geometry DEF F IndexedFaceSet { colorPerVertex FALSE
  coord Coordinate { point [ 0 0 0, 1 0 0, 1 1 0, 0 1 0, 2 2 2 ] }
  coordIndex [ 0 1 2 -1 0 2 3 -1 ] colorIndex [ 0x1, 0 ]
  color Color { color [ 1 0 0, 0 0 1 ] }
  texCoord TextureCoordinate { point [ 0 0 1 0 1 1 .5 +1e0 ] } texCoordIndex [ 0 1 2 -1 0 2 3 -1 ]
  normal Normal { vector [ 0 0 1 ] } } }
""")
    g = s.node("F")
    np.testing.assert_array_equal(g.colors[1], [0, 0, 1])  # the first face's colour index 0x1
    np.testing.assert_array_equal(g.colors[3], [1, 0, 0])
    np.testing.assert_array_equal(g.colors[4], [0.8, 0.8, 0.8])  # unused vertex: grey
    assert g.tex_points[3].tolist() == [0.5, 1.0] and list(g.tex_index) == [0, 1, 2, 0, 2, 3]
    assert s.shapes()[0][0].appearance.texture_url == "skin.jpg"


def test_comments_inside_arrays_may_hold_brackets():
    s = parse(H + "Shape { geometry DEF F IndexedFaceSet { coord Coordinate { point [ 1 2 3 # ] tricky\n"
                  " 4 5 6 # more ]\n 7 8 9 ] } coordIndex [ 0 1 2 ] } }")
    assert s.node("F").points[:, 0].tolist() == [1, 4, 7]


def test_polygons_with_fewer_than_three_vertices_are_dropped_with_a_warning():
    with pytest.warns(vrml97.VRMLWarning, match="1 polygon"):
        s = vrml97.parse(H + "Shape { geometry DEF F IndexedFaceSet { coord Coordinate { point [0 0 0 1 0 0 "
                             "0 1 0] } coordIndex [ 0 1 -1 -1 0 1 2 -1 ] } }")
    assert list(s.node("F").face_sizes) == [3]


# -- errors -----------------------------------------------------------------------------------
@pytest.mark.parametrize("text, line, col, message", [
    ("#VRML V1.0 ascii\n", 1, 1, "found '#VRML V1.0 ascii' (VRML 1.0 is not supported)"),
    ("", 1, 1, "expected the header '#VRML V2.0 utf8'"),
    (H + "Transform [ ]", 2, 11, "expected '{' after node type Transform, found '['"),
    (H + "DEF 1x Group {}", 2, 5, "expected a node name after DEF, found '1x'"),
    (H + "Transform {\n  translation 1 2 }", 3, 19, "expected a number for translation of Transform, found '}'"),
    (H + "Shape { geometry IndexedFaceSet { coord Coordinate {\n point [ 1 2 3, 4 x 6 ] } } }", 3, 19,
     "expected a number or ']' in point of Coordinate, found 'x'"),
    (H + "Coordinate { point [ 1 2 3 4 ] }", 2, 20, "point of Coordinate holds 4 numbers, expected a multiple of 3"),
    (H + "Coordinate { point [ 1 2 3", 2, 20, "'[' of point of Coordinate is never closed"),
    (H + "Shape { geometry IndexedFaceSet { coord Coordinate { point [0 0 0] }\n coordIndex [ 0 1 2 ] } }",
     3, 2, "coordIndex refers to point 2, but there are only 1"),
    (H + "Shape { geometry USE Nope }", 2, 18, "USE Nope: no node DEF Nope before this point"),
    (H + "Group { children [ Shape {", 2, 27, "expected a field of Shape or '}', found end of file"),
    (H + 'WorldInfo { title "abc }', 2, 19, "unterminated string"),
    (H + "Shape { geometry IndexedFaceSet { solid yes } }", 2, 41, "expected TRUE or FALSE for solid"),
    (H + "Shape { geometry Material { } }", 2, 9, "geometry of Shape must be a geometry node, found Material"),
    (H + "Foo { a [ { ] }", 2, 13, "expected '}' to close the '{' of line 2, found ']'"),
    (H + "Foo { a { b }", 2, 5, "'{' is never closed"),
    (H + "Group { children [ ] } \x01", 2, 24, "unexpected character '\\x01'"),
    (H + "Coordinate { point [ 1e999 0 0 ] }", 2, 22, "number 1e999 out of range"),
    (H + "Shape { geometry IndexedFaceSet { coord Coordinate { point [0 0 0 1 1 1 2 2 2] }\n coordIndex [ 0 1 2 -1 ]"
     "\n texCoord TextureCoordinate { point [0 0 1 1 1 0] } texCoordIndex [ 0 1 2 -1 0 1 2 ] } }", 4, 53,
     "texCoordIndex does not have the -1 structure of coordIndex"),
    (H + "Shape { geometry IndexedFaceSet { coordIndex [ 0 -2 1 ] } }", 2, 35, "negative index -2"),
])
def test_errors_say_where_and_what(text, line, col, message):
    e = err(text)
    assert (e.line, e.column) == (line, col), str(e)
    assert message in str(e) and str(e).startswith(f"x.wrl:{line}:{col}: ")


def test_deep_nesting_is_an_input_error_not_a_recursion_error():
    deep = H + "Group { children [ " * (MAX_DEPTH + 5) + "] }" * (MAX_DEPTH + 5)
    assert "nested deeper than" in str(err(deep))
    ok = H + "Group { children [ " * 50 + "] }" * 50
    assert parse(ok).roots


def test_use_inside_use_cannot_blow_up_the_scene():
    text = H + "DEF G0 Group { children [ Shape { geometry IndexedFaceSet {} } ] }\n" + "".join(
        f"DEF G{k + 1} Group {{ children [ USE G{k} USE G{k} ] }}\n" for k in range(30))
    e = err(text)
    assert "expands to more than" in str(e) and e.line == 20  # roots G0..G18: sum of 3 * 2**k - 1 > 1e6


def test_missing_file_and_bad_bytes(tmp_path):
    with pytest.raises(InputError, match="cannot read the VRML file"):
        vrml97.read(tmp_path / "none.wrl")
    (tmp_path / "z.wrl").write_bytes(b"\x1f\x8b\x08garbage")
    with pytest.raises(InputError, match="corrupt gzip"):
        vrml97.read(tmp_path / "z.wrl")
    (tmp_path / "l.wrl").write_bytes(H.encode() + b'WorldInfo { title "caf\xe9" }')
    with pytest.warns(vrml97.VRMLWarning, match="not valid UTF-8"):
        assert vrml97.read(tmp_path / "l.wrl").title == "caf\ufffd"


# -- other readers accept our output ------------------------------------------------------------
def test_pyvrml97_parses_our_output_and_sees_the_def_names():
    from vrml.vrml97 import parser

    ok, result, _ = parser.buildParser().parse(vrml97.dumps(tiny_scene()))
    assert ok
    sg = result[1]
    for name in ("Head", "FaceShape", "Face", "Jaw", "TeethShape", "Teeth"):
        assert sg.getDEF(name) is not None
    np.testing.assert_allclose(sg.getDEF("Face").coord.point, tiny_scene().node("Face").points, rtol=1e-6)
    assert list(sg.getDEF("Face").coordIndex) == [0, 1, 2, 3, -1, 3, 2, 4, -1]


def test_pymeshlab_loads_our_wrl(tmp_path):
    import pymeshlab

    vrml97.write(tiny_scene(), tmp_path / "m.wrl")
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(tmp_path / "m.wrl"))
    assert ms.current_mesh().vertex_number() == 5 + 3
    assert ms.current_mesh().face_number() == 2 + 1 + 1  # the quad is split in two


# -- fuzzing: only InputError may escape ---------------------------------------------------------
def _only_input_errors(text: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            vrml97.parse(text, path="f.wrl")
        except InputError:
            pass


VALID = vrml97.dumps(tiny_scene(), "PROTO P [ field SFInt32 a 1 ] { Group {} }\nP { a 2 }\n")
_TOKENS = ["{", "}", "[", "]", "DEF", "USE", "X", "Transform", "Shape", "Group", "IndexedFaceSet", "Coordinate",
           "coord", "point", "coordIndex", "children", "geometry", "translation", "PROTO", "EXTERNPROTO", "ROUTE",
           "TO", ".", "IS", "NULL", "TRUE", "FALSE", "-1", "0", "1.5", "1e999", "0x1F", '"s"', '"', "#c\n", ",",
           "texCoordIndex", "colorPerVertex", "solid", "Switch", "choice", "Foo", "url", "\n"]


@given(st.binary(max_size=300), st.booleans())
def test_fuzz_random_bytes(data, with_header):
    text = (H if with_header else "") + data.decode("latin-1")
    _only_input_errors(text)


@given(st.lists(st.sampled_from(_TOKENS), max_size=60))
def test_fuzz_token_soup(tokens):
    _only_input_errors(H + " ".join(tokens))


@given(st.lists(st.tuples(st.integers(0, len(VALID)), st.integers(0, 8), st.text(max_size=4)), min_size=1,
                max_size=4))
def test_fuzz_mutated_valid_file(edits):
    text = VALID
    for pos, cut, insert in edits:
        text = text[:pos] + insert + text[pos + cut:]
    _only_input_errors(text)
