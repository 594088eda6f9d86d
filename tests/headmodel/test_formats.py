"""The format registry, OBJ, PLY, STL and OFF: round trips, other readers, garbled files, fuzzing."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from headmodel.errors import InputError
from headmodel.formats import (MeshData, format_of, formats, obj, ply, read_mesh, read_scene, write_mesh)
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform

RNG = np.random.default_rng(7)
V = RNG.uniform(-120, 120, (8, 3))
F = np.array([[0, 1, 2], [2, 3, 0], [4, 5, 6], [6, 7, 4], [1, 5, 6]])
C = RNG.uniform(0, 1, (8, 3))
N = RNG.normal(size=(8, 3))
N /= np.linalg.norm(N, axis=1, keepdims=True)


def quad_scene() -> Scene:
    face = IndexedFaceSet("Face", V[:6], [4, 3, 3], [0, 1, 2, 3, 3, 2, 4, 4, 2, 5],
                          tex_points=[[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.8]],
                          tex_index=[5, 1, 2, 3, 3, 2, 4, 4, 2, 0], colors=C[:6])
    hair = IndexedFaceSet("Hair", V[4:], [4], [0, 1, 2, 3])
    return Scene([Transform("Head", [Shape(None, face, Appearance(texture_url="skin.png")), Shape(None, hair)],
                            translation=[0, 10, 0])])


# -- registry -----------------------------------------------------------------------------------
def test_registry_dispatches_by_suffix_and_lists_choices():
    assert format_of("a/b.WRL").name == "vrml97" and format_of("x.wrl.gz").name == "vrml97"
    assert {f.name for f in formats().values()} == {"vrml97", "obj", "ply", "stl", "off", "gltf"}
    with pytest.raises(InputError, match=r"unknown mesh format '\.fbx'; pick one of: .glb, .obj, .off, .ply, .stl, "
                                         r"\.vrml, \.wrl, \.wrl\.gz, \.wrz"):
        read_mesh("head.fbx")
    with pytest.raises(InputError, match="no such file"):
        read_mesh("nowhere/head.ply")


@pytest.mark.parametrize("suffix", [".wrl", ".obj", ".ply", ".off", ".stl"])
def test_every_format_round_trips_a_triangle_mesh(tmp_path, suffix):
    write_mesh(tmp_path / f"m{suffix}", (V, F))
    back = read_mesh(tmp_path / f"m{suffix}")
    tol = 2e-5 if suffix == ".stl" else 0.0  # STL stores float32
    np.testing.assert_allclose(back.points, V, atol=tol, rtol=0)
    np.testing.assert_array_equal(back.faces, F)


def test_read_scene_of_a_flat_format_is_one_named_mesh(tmp_path):
    write_mesh(tmp_path / "s.ply", MeshData(V, F))
    scene = read_scene(tmp_path / "s.ply")
    assert list(scene.meshes()) == ["Mesh"] and scene.node("Mesh").n_faces == len(F)


def test_vrml_read_mesh_is_in_world_coordinates(tmp_path):
    write_mesh(tmp_path / "h.wrl", quad_scene())
    m = read_mesh(tmp_path / "h.wrl")
    np.testing.assert_allclose(m.points, np.concatenate([V[:6], V[4:]]) + [0, 10, 0])
    assert m.n_faces == 2 + 1 + 1 + 2 and m.tex_points is None and m.colors is None  # Hair has neither


# -- PLY ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("double", [True, False])
def test_ply_mesh_round_trip_with_colours_and_normals(tmp_path, binary, double):
    p = tmp_path / "m.ply"
    ply.write(p, MeshData(V, F, C, N), binary=binary, double=double)
    back = read_mesh(p)
    np.testing.assert_allclose(back.points, V, atol=0 if double else 1e-4)
    np.testing.assert_array_equal(back.faces, F)
    np.testing.assert_allclose(back.colors, C, atol=0.5 / 255 + 1e-9)
    np.testing.assert_allclose(back.normals, N, atol=0 if double else 1e-6)


@pytest.mark.parametrize("binary", [True, False])
def test_ply_point_cloud_round_trip_and_open3d_reads_it(tmp_path, binary):
    import open3d as o3d

    p = tmp_path / "pc.ply"
    write_mesh(p, MeshData(V, colors=C, normals=N), binary=binary)
    back = read_mesh(p)
    assert back.is_point_cloud and "element face" not in p.read_bytes()[:400].decode("latin-1")
    np.testing.assert_array_equal(back.points, V)
    pc = o3d.io.read_point_cloud(str(p))
    np.testing.assert_array_equal(np.asarray(pc.points), V)
    np.testing.assert_allclose(np.asarray(pc.colors), C, atol=0.5 / 255 + 1e-9)


def test_open3d_reads_our_ply_mesh(tmp_path):
    import open3d as o3d

    ply.write(tmp_path / "m.ply", MeshData(V, F, C))
    m = o3d.io.read_triangle_mesh(str(tmp_path / "m.ply"))
    np.testing.assert_array_equal(np.asarray(m.vertices), V)
    np.testing.assert_array_equal(np.asarray(m.triangles), F)


def test_ply_of_a_scene_is_triangulated_world_geometry(tmp_path):
    write_mesh(tmp_path / "s.ply", quad_scene())
    m = read_mesh(tmp_path / "s.ply")
    assert m.n_points == 6 + 4 and m.n_faces == 6 and m.colors is None
    assert m.texture == str(tmp_path / "skin.png")


def test_ply_quads_from_other_tools_are_triangulated(tmp_path):
    (tmp_path / "q.ply").write_text("ply\nformat ascii 1.0\ncomment made elsewhere\nelement vertex 4\nproperty float x\n"
                                    "property float y\nproperty float z\nelement face 1\n"
                                    "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                                    "4 0 1 2 3\n")
    assert read_mesh(tmp_path / "q.ply").faces.tolist() == [[0, 1, 2], [0, 2, 3]]


@pytest.mark.parametrize("content, message", [
    (b"", "empty PLY file"),
    (b"solid x\n", "not a PLY file"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\n", "no 'end_header'"),
    (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nbogus line\nend_header\n", "unexpected PLY header line"),
    (b"ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nproperty float y\nproperty float z\n"
     b"end_header\n\x00\x00", "truncated"),
    (b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
     b"end_header\n0 0 0\n1 1 1\n", "truncated in element 'vertex'"),
    (b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nend_header\n", "no vertices"),
])
def test_garbled_ply_is_an_input_error_naming_the_file(tmp_path, content, message):
    p = tmp_path / "bad.ply"
    p.write_bytes(content)
    with pytest.raises(InputError, match=message) as e:
        read_mesh(p)
    assert str(e.value).startswith(str(p))


def test_truncated_binary_ply_mesh_is_refused(tmp_path):
    p = tmp_path / "t.ply"
    ply.write(p, MeshData(V, F))
    p.write_bytes(p.read_bytes()[:-20])
    with pytest.raises(InputError, match="PLY file is truncated"):
        read_mesh(p)


# -- STL and OFF ----------------------------------------------------------------------------------
def test_stl_merges_corners_and_reads_ascii(tmp_path):
    (tmp_path / "a.stl").write_text("solid t\n" + "".join(
        f"facet normal 0 0 1\nouter loop\n{''.join(f'vertex {x} {y} 0' + chr(10) for x, y in tri)}endloop\nendfacet\n"
        for tri in ([(0, 0), (1, 0), (1, 1)], [(0, 0), (1, 1), (0, 1)])) + "endsolid t\n")
    m = read_mesh(tmp_path / "a.stl")
    assert m.n_points == 4 and m.n_faces == 2 and m.normals is None


def test_off_colours_and_polygons(tmp_path):
    write_mesh(tmp_path / "c.off", MeshData(V, F, C))
    back = read_mesh(tmp_path / "c.off")
    np.testing.assert_allclose(back.colors, C, atol=0.5 / 255 + 1e-6)
    (tmp_path / "q.off").write_text("OFF\n# a comment\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n4 0 1 2 3\n3 1 4 2\n")
    assert read_mesh(tmp_path / "q.off").faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 2]]


@pytest.mark.parametrize("name, content, message", [
    ("x.stl", b"hello world, not an stl", "not an STL file"),
    ("x.stl", b"\x00" * 80 + b"\x00\x00\x00\x00", "holds no triangles"),
    ("x.stl", b"solid x\nfacet garbage\n", "MeshLab cannot read the STL file"),
    ("x.off", b"PLY 1 2 3", "not an OFF file"),
    ("x.off", b"OFF\nthree 1 0\n", "vertex, face and edge counts"),
    ("x.off", b"OFF\n4 1 0\n0 0 0\n", "OFF file is truncated"),
    ("x.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "refers to a vertex outside 0..2"),
    ("x.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n", "needs 3 numbers, found 2"),
    ("x.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n5 0 1 2\n", "announces 5 corners but has fewer"),
])
def test_garbled_stl_and_off(tmp_path, name, content, message):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(InputError, match=message):
        read_mesh(tmp_path / name)


# -- OBJ ---------------------------------------------------------------------------------------
def test_obj_round_trip_keeps_groups_quads_uv_index_colours(tmp_path):
    scene = quad_scene()
    obj.write(tmp_path / "h.obj", scene)
    back = obj.read(tmp_path / "h.obj")
    assert list(back.meshes()) == ["Face", "Hair"]
    face, want = back.node("Face"), scene.node("Face")
    np.testing.assert_array_equal(face.points, want.points + [0, 10, 0])  # world coordinates
    np.testing.assert_array_equal(face.face_sizes, [4, 3, 3])
    np.testing.assert_array_equal(face.face_index, want.face_index)
    np.testing.assert_array_equal(face.tex_points[face.tex_index], want.tex_points[want.tex_index])
    np.testing.assert_array_equal(face.colors, want.colors)
    assert back.node("Hair").colors is None and back.node("Hair").tex_points is None
    assert back.shapes()[0][0].appearance.texture_url == "skin.png"
    assert (tmp_path / "h.mtl").exists()


def test_obj_single_group_keeps_every_vertex_in_order(tmp_path):
    (tmp_path / "o.obj").write_text("# exporter\nmtllib missing.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 9 9 9\nv 1 1 0\n"
                                    "vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 4/3\n")
    with pytest.warns(UserWarning, match="mtllib missing.mtl not found"):
        s = obj.read(tmp_path / "o.obj")
    g = s.node("thing")
    assert g.n_points == 4 and g.points[2].tolist() == [9, 9, 9] and list(g.face_index) == [0, 1, 3]


def test_obj_styles_other_tools_write(tmp_path):
    (tmp_path / "s.obj").write_text(
        "v 0 0 0 255 0 0\nv 1 0 0 0 255 0\n  v 1 1 0 0 0 255\nv\t0 1 0 0 0 0\nvn 0 0 1\n"
        "g a\nf 1//1 2//1 3//1\ng b\nf -4 -2 -1   # relative\ng a\nf 1 3 4\n")
    s = obj.read(tmp_path / "s.obj")
    a, b = s.node("a"), s.node("b")
    assert a.points.shape == (4, 3) and list(a.face_sizes) == [3, 3] and list(a.face_index) == [0, 1, 2, 0, 2, 3]
    assert b.points.tolist() == [[0, 0, 0], [1, 1, 0], [0, 1, 0]]
    np.testing.assert_array_equal(a.colors[:3], np.eye(3))  # 0..255 scaled to 0..1


def test_obj_read_arrays_is_global_and_vectorized_on_a_big_grid(tmp_path):
    n = 120
    u, v = np.meshgrid(np.arange(n), np.arange(n))
    P = np.stack([u.ravel(), v.ravel(), np.zeros(n * n)], 1) * 1.5
    ij = np.arange(n * n).reshape(n, n)
    Q = np.stack([ij[:-1, :-1].ravel(), ij[:-1, 1:].ravel(), ij[1:, 1:].ravel(), ij[1:, :-1].ravel()], 1)
    obj.write(tmp_path / "g.obj", IndexedFaceSet("Grid", P, [4] * len(Q), Q.ravel(), tex_points=P[:, :2] / n))
    a = obj.read_arrays(tmp_path / "g.obj")
    np.testing.assert_array_equal(a.points, P)
    np.testing.assert_array_equal(a.face_index, Q.ravel())
    np.testing.assert_array_equal(a.tex_index, Q.ravel())
    assert a.groups == [None, "Grid"] and set(a.face_group.tolist()) == {1}


@pytest.mark.parametrize("text, line, message", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "face refers to v 4, but the file has 3 v lines"),
    ("v 0 0 0\nv 1 x 0\n", 2, "expected a number on a v line, found 'x'"),
    ("v 0 0\n", 1, "a v line needs x y z"),
    ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "a face needs at least 3 corners"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", 4, "face refers to v 0"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2/a 3\n", 4, "expected a face corner"),
    ("v 0 0 0\nv 1 0 0\nf -3 1 2\nv 0 1 0\n", 3, "face refers to v -3, but the file has 3 v lines before it"),
])
def test_obj_errors_name_the_line(tmp_path, text, line, message):
    (tmp_path / "e.obj").write_text(text)
    with pytest.raises(InputError, match=message) as e:
        obj.read(tmp_path / "e.obj")
    assert e.value.line == line


def test_obj_point_cloud(tmp_path):
    (tmp_path / "p.obj").write_text("v 0 0 0 0.5 0.5 0.5\nv 1 2 3 1 1 1\n")
    m = read_mesh(tmp_path / "p.obj")
    assert m.is_point_cloud and m.points.tolist() == [[0, 0, 0], [1, 2, 3]] and m.colors[0, 0] == 0.5


_OBJ_TOKENS = ["v", "vt", "vn", "f", "g", "o", "usemtl", "1", "-1", "0", "2/1", "1//2", "3/1/2", "-2/-1", "x", "1e9",
               "nan", "#", "\n", " ", "\t", "/", "99999999999999999999"]


@given(st.lists(st.sampled_from(_OBJ_TOKENS), max_size=60))
def test_fuzz_obj_reader(tmp_path_factory, tokens):
    p = tmp_path_factory.mktemp("fz") / "f.obj"
    p.write_text(" ".join(tokens))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            obj.read(p)
        except InputError:
            pass


def _mutated(tmp_path_factory, name: str, data: bytes, edits) -> None:
    for pos, cut, insert in edits:
        pos %= len(data) + 1
        data = data[:pos] + insert + data[pos + cut:]
    p = tmp_path_factory.mktemp("fz") / name
    p.write_bytes(data)
    try:
        read_mesh(p)
    except InputError:
        pass


_EDITS = st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 6), st.binary(max_size=3)), min_size=1, max_size=4)


def _valid(name: str, **options) -> bytes:
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        write_mesh(Path(d) / name, MeshData(V, F, C, N if name.endswith(".ply") else None), **options)
        return (Path(d) / name).read_bytes()


_PLY_BIN, _PLY_TXT, _OFF = _valid("a.ply"), _valid("a.ply", binary=False), _valid("a.off")


@given(st.sampled_from([_PLY_BIN, _PLY_TXT]), _EDITS)
def test_fuzz_ply_reader(tmp_path_factory, data, edits):
    _mutated(tmp_path_factory, "f.ply", data, edits)


@given(_EDITS)
def test_fuzz_off_reader(tmp_path_factory, edits):
    _mutated(tmp_path_factory, "f.off", _OFF, edits)
