"""glTF export of the generic head: morph targets and node drives replay the ADT exactly.

Random FAP vectors: tests/export_cases.py.

The glb is read back by :mod:`headmodel.formats.gltf_read`, whose player knows only the
file (extras records and node drives), and compared with the float64 ADT evaluation that
``headforge pose`` runs.  Threshold 1e-3 mm (the issue's); the measured error is about
1e-5 mm, float32 storage of positions in metres (1e-7 relative on a 100 mm head).
"""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from headmodel.adt_eval import compile_adt
from headmodel.blend_targets import mesh_targets, target_weights
from headmodel.errors import InputError
from headmodel.fap_values import FAPValues
from headmodel.formats import fap, gltf_read, vrml97
from headmodel.formats.gltf_read import parse_glb, read_accessor
from headmodel.formats.gltf import GlbOptions, build_glb, write_glb
from headmodel.generic import generic_dir
from pipeline.cli import app
from helpers.export_cases import TOL_MM, generic_model, random_values

MODEL = generic_dir()


@pytest.fixture(scope="module")
def model():
    return generic_model()


@pytest.fixture(scope="module")
def glb(model, tmp_path_factory):
    scene, adt = model
    path = tmp_path_factory.mktemp("glb") / "head.glb"
    write_glb(path, scene, adt, base_dir=MODEL)
    return path


def test_200_random_fap_vectors_match_pose(model, glb):
    scene, adt = model
    compiled = compile_adt(adt, scene, dtype=np.float64)
    back = gltf_read.read(glb)
    rng = np.random.default_rng(20)
    worst = {}
    for _ in range(200):
        fv = random_values(adt, rng)
        ref, got = compiled.apply(scene, fv), back.pose(fv)
        assert np.abs(ref.node("Face").points - got.node("Face").points).max() < TOL_MM
        for name in ("Face", "Tongue", "Hair", "LowerTeeth", "LeftEye", "RightEye", "UpperTeeth"):
            err = np.abs(ref.world_points(name) - got.world_points(name)).max()
            worst[name] = max(worst.get(name, 0.0), err)
    assert max(worst.values()) < TOL_MM, worst


def test_pose_command_equals_the_glb(glb, tmp_path):
    posed = tmp_path / "posed.wrl"
    values = "open_jaw=700,raise_l_cornerlip=-300,head_yaw=20000,yaw_l_eyeball=-40000,viseme=aa:oh:20"
    res = CliRunner().invoke(app, ["pose", str(MODEL), "--values", values, "-o", str(posed)])
    assert res.exit_code == 0, res.output
    ref = vrml97.read(posed)
    from pipeline.pose_values import merge_values, parse_values
    got = gltf_read.read(glb).pose(merge_values(None, parse_values(values)))
    for name in ("Face", "LowerTeeth", "LeftEye"):
        assert np.abs(ref.world_points(name) - got.world_points(name)).max() < TOL_MM


def test_extras_in_the_agreed_shape(model, glb):
    scene, adt = model
    doc, _ = parse_glb(glb.read_bytes())
    face = next(m for m in doc["meshes"] if m["name"] == "Face")
    recs = face["extras"]["headforge"]["targets"]
    names = face["extras"]["targetNames"]
    assert len(recs) == len(names) == len(face["primitives"][0]["targets"]) == len(face["weights"])
    jaw = [r for r in recs if r.get("fap") == 3]
    assert jaw == [{"fap": 3, "start": 0, "end": 435}, {"fap": 3, "start": 435, "end": 802},
                   {"fap": 3, "start": 802, "end": 1080}]
    assert names[recs.index(jaw[0])] == "open_jaw[0,435]"
    assert {"viseme": "aa", "start": 0, "end": 63} in recs or any(r.get("viseme") == "aa" for r in recs)
    assert any(r.get("expression") == "joy" for r in recs)
    assert all(set(r) in ({"fap", "start", "end"}, {"viseme", "start", "end"}, {"expression", "start", "end"})
               for r in recs)
    assert set(face["extras"]["headforge"]["fapu"]) == {"ES0", "IRISD0", "ENS0", "MNS0", "MW0"}
    assert face["extras"]["headforge"]["fapu"]["MNS0"] == pytest.approx(adt.fapu["MNS0"] / 1000)
    n_face_intervals = sum(m.n_intervals for t in adt.tables for m in t.meshes if m.node == "Face")
    assert len(recs) == n_face_intervals


def test_scene_graph_names_units_and_texture(model, glb):
    scene, _ = model
    doc, _ = parse_glb(glb.read_bytes())
    names = {n.get("name") for n in doc["nodes"]}
    assert {"HeadX", "HeadY", "HeadZ", "Jaw", "LeftEyeX", "LeftEyeY", "RightEyeX", "RightEyeY", "Face", "Hair",
            "UpperTeeth", "LowerTeeth", "Tongue", "LeftEye", "RightEye"} <= names
    assert doc["images"] and all(i["mimeType"] in ("image/png", "image/jpeg") for i in doc["images"])
    back = gltf_read.read(glb)
    for name, ifs in scene.meshes().items():
        got = back.scene.world_points(name)
        assert got.shape == ifs.points.shape
        assert np.abs(got - scene.world_points(name)).max() < TOL_MM
    face = next(m for m in doc["meshes"] if m["name"] == "Face")
    pos = doc["accessors"][face["primitives"][0]["attributes"]["POSITION"]]
    assert 0.1 < pos["max"][1] - pos["min"][1] < 0.5          # a head in metres


@pytest.mark.parametrize("mode", ["always", "never"])
def test_sparse_and_dense_targets_play_the_same(model, glb, mode):
    scene, adt = model
    data = build_glb(scene, adt, base_dir=MODEL, options=GlbOptions(sparse=mode))
    doc, _ = parse_glb(data)
    face = next(m for m in doc["meshes"] if m["name"] == "Face")
    sparse = ["sparse" in doc["accessors"][t["POSITION"]] for t in face["primitives"][0]["targets"]]
    assert all(sparse) if mode == "always" else not any(sparse)
    auto_doc, _ = parse_glb(glb.read_bytes())
    path = glb.parent / f"{mode}.glb"
    path.write_bytes(data)
    a, b = gltf_read.read(glb), gltf_read.read(path)
    fv = random_values(adt, np.random.default_rng(3))
    assert np.array_equal(a.pose(fv).node("Face").points, b.pose(fv).node("Face").points)
    assert len(data) > glb.stat().st_size if mode == "never" else True


def test_weights_of_the_writer_and_of_the_reader_agree(model, glb):
    """The writer's weights (animation clips) and the reader's (from the extras alone)."""
    scene, adt = model
    mt = mesh_targets(adt, {k: v.n_points for k, v in scene.meshes().items()})["Face"]
    back = gltf_read.read(glb)
    rng = np.random.default_rng(5)
    for _ in range(20):
        fv = random_values(adt, rng)
        w = target_weights(adt, mt, fv.low[None], fv.viseme[None], fv.expression[None])[0]
        assert np.allclose(w, back.weights("Face", fv), atol=1e-12)


def test_animation_clip_from_a_fap_stream(model, tmp_path):
    scene, adt = model
    n = 12
    stream = fap.FAPStream.empty(n, fps=30.0)
    stream.values[:, 2] = np.linspace(0, 1200, n)            # open_jaw past its last border
    stream.values[:, 48] = np.linspace(-30000, 30000, n)     # head_roll
    path = tmp_path / "clip.fap"
    fap.write(stream, path)
    stream = fap.read(path)                                  # .fap values are integers
    out = tmp_path / "talk.glb"
    res = CliRunner().invoke(app, ["export", str(MODEL), "--fap", str(path), "-o", str(out)])
    assert res.exit_code == 0, res.output
    doc, binary = parse_glb(out.read_bytes())
    (anim,) = doc["animations"]
    from headmodel.formats._gltf_buffer import read_accessor
    times = read_accessor(doc, binary, anim["samplers"][0]["input"])
    assert np.allclose(times, np.arange(n) / 30.0, atol=1e-6)
    face_node = next(i for i, nd in enumerate(doc["nodes"]) if nd.get("name") == "Face")
    ch = next(c for c in anim["channels"] if c["target"] == {"node": face_node, "path": "weights"})
    weights = read_accessor(doc, binary, anim["samplers"][ch["sampler"]]["output"]).reshape(n, -1)
    back = gltf_read.read(out)
    for i in (0, 5, n - 1):
        fv = FAPValues(low=np.nan_to_num(stream.values[i]))
        assert np.allclose(weights[i], back.weights("Face", fv), atol=1e-6)
    headz = next(i for i, nd in enumerate(doc["nodes"]) if nd.get("name") == "HeadZ")
    assert any(c["target"] == {"node": headz, "path": "rotation"} for c in anim["channels"])


def _cli(*args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], capture_output=True, text=True)


@pytest.mark.parametrize("args, what", [
    (["-o", "{tmp}/x.fbx"], ".glb or .usda"),
    (["-o", "{tmp}/x.glb", "--sparse", "some"], "--sparse"),
    (["-o", "{tmp}/x.glb", "--fap", "{tmp}/none.fap"], "none.fap"),
])
def test_export_errors_are_one_line_exit_2(tmp_path, args, what):
    p = _cli("export", MODEL, *[a.format(tmp=tmp_path) for a in args])
    assert p.returncode == 2 and what in p.stderr and p.stderr.strip().count("\n") == 0, p.stderr
    assert not (tmp_path / "x.glb").exists()


def test_reader_refuses_a_truncated_file(tmp_path):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x02\0\0\0")
    with pytest.raises(InputError, match="bad.glb"):
        gltf_read.read(bad)


def test_show_of_a_broken_glb_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"not a glb at all, just text")
    p = _cli("show", bad, "-o", tmp_path / "a.png")
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "broken.glb" in p.stderr


def test_show_renders_the_glb_like_the_model(glb, tmp_path):
    from PIL import Image
    a, b = tmp_path / "glb.png", tmp_path / "wrl.png"
    for src, out in ((glb, a), (MODEL, b)):
        r = CliRunner().invoke(app, ["show", str(src), "-o", str(out), "--size", "128", "--backend", "numpy"])
        assert r.exit_code == 0, r.output
    x = np.asarray(Image.open(a)).astype(int)
    y = np.asarray(Image.open(b)).astype(int)
    # the same head: only texture-filtering and triangulation-edge pixels differ
    assert (np.abs(x - y).max(axis=2) > 40).mean() < 0.01


def test_the_formats_registry_reads_and_writes_glb(model, glb, tmp_path):
    from headmodel.formats import format_of, read_mesh, read_scene, write_mesh
    scene, _ = model
    assert format_of("x.GLB").name == "gltf"
    back = read_scene(glb)
    assert set(back.meshes()) == set(scene.meshes())
    out = tmp_path / "plain.glb"
    write_mesh(out, back)                                   # a scene without an ADT: no targets
    again = read_scene(out)
    assert np.abs(again.world_points("Face") - scene.world_points("Face")).max() < TOL_MM
    assert read_mesh(out).faces.shape[1] == 3


def test_a_glb_from_another_writer_reads(tmp_path):
    """trimesh's glTF writer (node matrices, no HeadForge extras) through read_scene and show."""
    import trimesh  # a dev dependency (pyproject [dev], requirements.lock)
    box = trimesh.creation.box(extents=[100.0, 200.0, 50.0])
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="Box", transform=trimesh.transformations.translation_matrix([0, 0.01, 0]))
    path = tmp_path / "box.glb"
    path.write_bytes(scene.export(file_type="glb"))
    back = gltf_read.read_scene(path)
    (name,) = back.meshes()
    pts = back.world_points(name)
    assert pts.shape == (8, 3)
    assert np.allclose(pts.max(axis=0) - pts.min(axis=0), [100e3, 200e3, 50e3])   # glTF metres -> mm
    r = CliRunner().invoke(app, ["show", str(path), "-o", str(tmp_path / "box.png"), "--size", "64",
                                 "--backend", "numpy"])
    assert r.exit_code == 0, r.output
