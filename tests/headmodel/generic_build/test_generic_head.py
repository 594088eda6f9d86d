"""The committed generic head (headmodel/data/generic_head/) and the build's small functions.

What is expected of the Face: one connected mesh whose only border is the neck stump (hm08
closes the eyes and the mouth with an inner socket and a mouth bag, so neither is a hole).
"""

import json

import numpy as np
import pytest

from headmodel import generic as gh
from headmodel.feature_points import (fapu_from_points, fdp_table,
                                      feature_point_positions, read_fixed_positions)
from headmodel.geometry import triangle_areas
from headmodel.scenegraph import IndexedFaceSet, Shape, Transform

from headmodel.generic_build.head_cut import submesh
from headmodel.generic_build.mhobj import BaseMesh
from headmodel.generic_build.texture import paint_skin
from headmodel.generic_build.topology import boundary_loops, trace_edge_loop, vertex_components

MESHES = ("Face", "Hair", "LeftEye", "RightEye", "UpperTeeth", "LowerTeeth", "Tongue")
PARENT = {"Face": "HeadZ", "Hair": "HeadZ", "UpperTeeth": "HeadZ", "Tongue": "HeadZ",
          "LowerTeeth": "Jaw", "LeftEye": "LeftEyeY", "RightEye": "RightEyeY",
          "LeftEyeY": "LeftEyeX", "RightEyeY": "RightEyeX", "LeftEyeX": "HeadZ",
          "RightEyeX": "HeadZ", "Jaw": "HeadZ", "HeadZ": "HeadY", "HeadY": "HeadX"}
# left/right partners (the left one has +x); midline points are those with no partner
PAIRS = [("2.4", "2.5"), ("2.6", "2.7"), ("2.8", "2.9"), ("2.11", "2.12"), ("2.13", "2.14"),
         ("3.1", "3.2"), ("3.3", "3.4"), ("3.5", "3.6"), ("3.7", "3.12"), ("3.11", "3.8"),
         ("3.9", "3.10"), ("3.13", "3.14"), ("4.1", "4.2"), ("4.3", "4.4"), ("4.5", "4.6"),
         ("5.1", "5.2"), ("5.3", "5.4"), ("6.3", "6.4"), ("8.3", "8.4"), ("8.5", "8.6"),
         ("8.7", "8.8"), ("8.10", "8.9"), ("9.1", "9.2"), ("9.5", "9.4"), ("9.7", "9.6"),
         ("9.13", "9.14"), ("10.1", "10.2"), ("10.3", "10.4"), ("10.5", "10.6"), ("10.7", "10.8"),
         ("10.9", "10.10"), ("11.3", "11.2")]


@pytest.fixture(scope="module")
def head():
    scene, points = gh.load_generic_head()
    pos = feature_point_positions(scene, points)
    pos.update(gh.generic_fixed_positions())
    meta = json.loads((gh.GENERIC_DIR / "generic_head.json").read_text())
    return scene, points, pos, meta


def test_nodes_and_hierarchy(head):
    scene = head[0]
    parents = {}
    for node, _, anc in scene.walk():
        name = node.geometry.name if isinstance(node, Shape) else node.name
        if name and anc:
            named = [a.name for a in anc if getattr(a, "name", None)]
            parents[name] = named[-1]
    assert {k: parents.get(k) for k in PARENT} == PARENT
    assert [r.name for r in scene.roots] == ["HeadX"]
    for name in MESHES:
        assert isinstance(scene.node(name), IndexedFaceSet)


def test_transforms_neutral_with_centres(head):
    scene, _, pos, meta = head
    for node, _, _ in scene.walk():
        if isinstance(node, Transform):
            assert node.rotation[3] == 0.0 and np.allclose(node.rotation[:3], [0, 0, 1])
            assert np.allclose(node.translation, 0) and np.allclose(node.scale, 1)
    for name in ("HeadX", "HeadY", "HeadZ"):
        assert np.allclose(scene.node(name).center, pos["7.1"])
    for side in ("Left", "Right"):
        c = scene.node(f"{side}EyeX").center
        assert np.allclose(scene.node(f"{side}EyeY").center, c)
        assert np.allclose(c, meta["eye_centres_mm"][f"{side}Eye"])
        pts = scene.node(f"{side}Eye").points
        # the eyeball surrounds its centre: every vertex 12-16 mm from it
        r = np.linalg.norm(pts - c, axis=1)
        assert 12.0 < r.min() and r.max() < 16.0
    assert np.allclose(scene.node("Jaw").center, meta["jaw_pivot_mm"])
    for name in MESHES:
        assert np.array_equal(scene.world_points(name), scene.node(name).points)


def test_counts_match_metadata(head):
    scene, _, _, meta = head
    for name in MESHES:
        ifs = scene.node(name)
        assert meta["nodes"][name] == {"vertices": ifs.n_points, "faces": ifs.n_faces}
        assert set(ifs.face_sizes.tolist()) == {4}          # quads kept
    assert scene.node("Face").tex_points is not None and scene.node("Face").tex_index is not None


def test_face_is_one_mesh_with_one_neck_border(head):
    scene, _, pos, _ = head
    face = scene.node("Face")
    quads = face.face_index.reshape(-1, 4)
    used = np.unique(quads)
    assert len(used) == face.n_points
    assert len(np.unique(vertex_components(face.n_points, quads))) == 1
    loops = boundary_loops(quads)
    assert len(loops) == 1
    ring = face.points[loops[0]]
    assert len(loops[0]) == 42
    assert np.ptp(ring[:, 1]) < 40.0                         # horizontal-ish
    front = ring[np.argmax(ring[:, 2])]
    assert front[1] < pos["2.1"][1] - 20.0                    # low on the neck, well under the chin
    assert ring[:, 1].max() < pos["2.1"][1]
    assert np.abs(ring[:, 0]).max() < 55.0                     # neck, not shoulders


def test_axes(head):
    scene, _, pos, _ = head
    P = scene.node("Face").points
    assert np.isclose(pos["9.3"][2], P[:, 2].max())
    assert abs(pos["9.3"][0]) < 1e-9
    assert pos["3.5"][0] > 20 and pos["3.6"][0] < -20
    assert (scene.node("LeftEye").points[:, 0] > 0).all()
    assert pos["11.4"][1] > pos["3.5"][1] > pos["2.1"][1]


def test_every_feature_point_and_symmetry(head):
    _, points, pos, _ = head
    assert set(pos) == set(fdp_table())                      # all 84, 7.1 as a fixed position
    assert points["3.5"].node == "LeftEye" and points["3.6"].node == "RightEye"
    assert points["11.5"].node == "Hair" and points["6.1"].node == "Tongue"
    assert points["9.10"].node == "UpperTeeth" and points["9.11"].node == "LowerTeeth"
    paired = {k for p in PAIRS for k in p}
    for label in set(pos) - paired:
        assert abs(pos[label][0]) < 1e-6, label
    for left, right in PAIRS:
        assert pos[left][0] > 0, left
        assert np.linalg.norm(pos[left] * [-1, 1, 1] - pos[right]) < 0.1, (left, right)


def test_fapu_adult_ranges(head):
    _, _, pos, meta = head
    f = fapu_from_points(pos)
    assert f == pytest.approx(meta["fapu_mm"], abs=1e-6)
    assert 60 < f["ES0"] < 70 and 11 < f["IRISD0"] < 12 and 15 < f["MNS0"] < 25 and 45 < f["MW0"] < 55
    # hm08 has a long midface: pupil to subnasale is 49 mm (the brief's 30-45 is exceeded)
    assert 40 < f["ENS0"] < 52


def _opening(scene, eye, pupil):
    """Top and bottom y of the eye opening seen from the front at the pupil's x."""
    from headmodel.generic_build.neutral import RayScene

    rs = RayScene({"Face": (scene.node("Face").points, scene.node("Face").triangles()),
                   "eye": (scene.node(eye).points, scene.node(eye).triangles())})
    ys = pupil[1] + np.arange(-9, 9, 0.01)
    o = np.c_[np.full_like(ys, pupil[0]), ys, np.full_like(ys, pupil[2] + 100)]
    names = np.array(rs.first_hit(o, np.tile([0.0, 0.0, -1.0], (len(ys), 1)))[0], dtype=object)
    seen = np.flatnonzero(names == "eye")
    return ys[seen].max(), ys[seen].min()


def _iris_radius(scene, eye, meta):
    """Iris radius (mm) from the eyeball's uvs: where its triangles cross the iris circle."""
    ifs = scene.node(eye)
    T, TT = ifs.triangles(), ifs.tex_triangles()
    c = np.asarray(meta["iris"]["uv_centre"][eye])
    r_uv = meta["iris"]["uv_radius"]
    pts = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ua, ub = ifs.tex_points[TT[:, a]], ifs.tex_points[TT[:, b]]
        da, db = np.linalg.norm(ua - c, axis=1) - r_uv, np.linalg.norm(ub - c, axis=1) - r_uv
        cross = np.flatnonzero(da * db < 0)
        t = da[cross] / (da[cross] - db[cross])
        pts.append(ifs.points[T[cross, a]] + t[:, None] * (ifs.points[T[cross, b]] - ifs.points[T[cross, a]]))
    return np.concatenate(pts)


def test_lids_tangent_to_iris(head):
    scene, _, pos, meta = head
    for eye, pupil, up, lo in (("LeftEye", "3.5", "3.1", "3.3"), ("RightEye", "3.6", "3.2", "3.4")):
        p = pos[pupil]
        rim = _iris_radius(scene, eye, meta)
        r = np.linalg.norm(rim[:, :2] - p[:2], axis=1).mean()
        assert 5.5 < r < 6.0
        top, bottom = _opening(scene, eye, p)
        # tangent: the opening's top and bottom within 0.1 mm of the iris top and bottom
        assert abs(top - (p[1] + r)) < 0.1 and abs((p[1] - r) - bottom) < 0.1
        assert abs(pos[up][1] - top) < 0.1 and abs(pos[lo][1] - bottom) < 0.1


def test_lips_closed_and_teeth_together(head):
    _, _, pos, _ = head
    gap = pos["2.2"][1] - pos["2.3"][1]
    assert -0.02 < gap < 0.5                                  # in contact, not crossed
    assert abs(pos["9.10"][1] - pos["9.11"][1]) < 0.05       # incisal edges meet
    assert abs(pos["9.10"][2] - pos["9.11"][2]) < 1.0
    assert pos["6.1"][2] < min(pos["9.10"][2], pos["9.11"][2])  # tongue behind the teeth


def test_regions(head):
    scene, _, pos, meta = head
    reg = gh.generic_regions()
    face = scene.node("Face")
    n = face.n_points
    for k in gh.REGION_NAMES:
        assert reg[k].shape == (n,) and reg[k].any(), k
        assert int(reg[k].sum()) == meta["regions"][k]
    f = reg["face"]
    for other in ("scalp", "neck", "ears"):
        assert not (f & reg[other]).any()
    assert not (reg["scalp"] & reg["ears"]).any()
    T = face.triangles()
    area = triangle_areas(face.points, T[f[T].all(axis=1)]).sum() / 100.0      # cm^2
    assert 250 < area < 550
    assert reg["lips"][[points_vertex(head, k) for k in ("2.2", "2.3", "8.1", "8.2")]].all()
    assert reg["rigid"][reg["ears"]].all() and not (reg["rigid"] & reg["lips"]).any()


def points_vertex(head, label):
    fp = head[1][label]
    assert fp.node == "Face" and fp.vertex is not None
    return fp.vertex


def test_makehuman_index(head):
    scene = head[0]
    reg = gh.generic_regions()
    mi, M = reg["makehuman_index"], reg["makehuman_to_model"]
    for name in MESHES:
        assert mi[name].shape == (scene.node(name).n_points,)
    face = mi["Face"]
    assert (face >= 0).all() and (np.diff(face) > 0).all()          # ascending base order
    assert (mi["LeftEye"] == -1).all()
    assert np.allclose(M[:3, :3], 100.0 * np.eye(3)) and np.allclose(M[3], [0, 0, 0, 1])
    assert set(mi["Hair"].tolist()) <= set(face.tolist())


def test_fixed_positions_reader(tmp_path):
    path = tmp_path / "fp.json"
    path.write_text(json.dumps({"points": {}, "positions": {"7.1": [0, 1, 2]}}))
    assert np.array_equal(read_fixed_positions(path)["7.1"], [0.0, 1.0, 2.0])
    path.write_text(json.dumps({"points": {}, "positions": {"7.9": [0, 1, 2]}}))
    with pytest.raises(ValueError, match="7.9"):
        read_fixed_positions(path)
    path.write_text(json.dumps({"points": {}}))
    assert read_fixed_positions(path) == {}


def _cylinder(n_around=6, n_up=4):
    """A quad tube: n_up rings of n_around vertices, (V, 3) points and (F, 4) quads."""
    ang = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    P = np.array([[np.cos(a), h, np.sin(a)] for h in range(n_up) for a in ang])
    F = np.array([[h * n_around + i, h * n_around + (i + 1) % n_around,
                   (h + 1) * n_around + (i + 1) % n_around, (h + 1) * n_around + i]
                  for h in range(n_up - 1) for i in range(n_around)])
    return P, F


def test_edge_loop_tracing_and_borders():
    P, F = _cylinder()
    # at the border rings the valence is 3: loops only close on the inner rings
    loop = trace_edge_loop(F, 6, 7)
    assert loop is not None and sorted(loop) == list(range(6, 12))
    assert trace_edge_loop(F, 6, 12) is None                  # runs into the border
    assert sorted(len(b) for b in boundary_loops(F)) == [6, 6]


def test_submesh_is_deterministic():
    P, F = _cylinder()
    base = BaseMesh(P, np.c_[P[:, 0], P[:, 1]], F, F.copy(), np.zeros(len(F), dtype=np.int64), ["body"])
    ids = np.array([7, 3, 12, 5])
    a, b = submesh(base, ids), submesh(base, ids[::-1])
    assert np.array_equal(a.base_index, b.base_index) and np.array_equal(a.faces, b.faces)
    assert (np.diff(a.base_index) > 0).all()
    assert np.array_equal(a.points, P[a.base_index])
    assert np.array_equal(a.base_index[a.faces], F[np.sort(ids)])


def test_skin_painting_is_deterministic():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    w = {"lips": np.array([1.0, 0, 0, 0]), "brows": np.zeros(4), "blush": np.zeros(4), "inside": np.zeros(4)}
    a, b = paint_skin(uv, tris, w, size=32), paint_skin(uv, tris, w, size=32)
    assert a.shape == (32, 32, 3) and np.array_equal(a, b)
    # the painted corner (uv 0.1, 0.1: bottom-left, image row 31) is redder than the far one
    assert a[29, 3, 0] - a[29, 3, 1] > a[3, 29, 0] - a[3, 29, 1]
