"""tests/data/generic_small.adt on the generic head: it is what its generator writes, it fits
the head, and `headforge animate` plays jaw, blink and eyeball yaw where they belong."""

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from headmodel import adt as adt_mod
from headmodel.feature_points import feature_point_positions
from headmodel.formats import fap
from headmodel.formats.fap import FAPStream
from headmodel.generic import generic_dir, load_generic_head
from pipeline.cli import app

DATA = Path(__file__).resolve().parents[2] / "data"
ADT_PATH = DATA / "generic_small.adt"
SIZE = 128
# frame -> (FAP number, value): neutral, jaw open, blink, yaw left, neutral again
FRAMES = [None, (3, 800), (19, 1024), (23, 40000), None]


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("generic") / "generic"
    d.mkdir()
    for name in ("generic_head.wrl", "skin.png", "iris.png"):
        shutil.copy(generic_dir() / name, d / name)
    shutil.copy(ADT_PATH, d / "generic_head.adt")
    return d


@pytest.fixture(scope="module")
def stream_file(tmp_path_factory):
    s = FAPStream.empty(len(FRAMES), fps=5, name="jaw_blink_yaw")
    s.values[:, [2, 18, 22]] = 0                 # sent in every frame
    for i, f in enumerate(FRAMES):
        if f:
            s.values[i, f[0] - 1] = f[1]
    path = tmp_path_factory.mktemp("fap") / "demo.fap"
    fap.write(s, path)
    return path


def test_committed_file_is_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("make_adt", DATA / "make_generic_small_adt.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert adt_mod.read(ADT_PATH) == mod.build(), \
        "tests/data/generic_small.adt is stale (the generic head changed?): rerun its generator"


def test_tables_fit_the_generic_head():
    scene, _ = load_generic_head()
    adt = adt_mod.read(ADT_PATH)
    adt_mod.validate(adt, scene, path=ADT_PATH)
    assert [(t.fap, t.name) for t in adt.tables] == [
        (3, "open_jaw"), (6, "stretch_l_cornerlip"), (19, "close_t_l_eyelid"), (23, "yaw_l_eyeball")]
    jaw, corner, lid, yaw = adt.tables
    assert [m.node for m in jaw.meshes] == ["Face"]
    assert [(t.node, t.field) for t in jaw.transforms] == [("Jaw", "rotation")]
    assert jaw.transforms[0].neutral.tolist() == [1, 0, 0, 0] and 0 < jaw.transforms[0].rate < 1
    assert all(m.n_intervals == 2 for t in (jaw, corner, lid) for m in t.meshes)
    tr = yaw.transforms[0]
    assert (tr.node, tr.field) == ("LeftEyeY", "rotation") and tr.neutral.tolist() == [0, 1, 0, 0]


def test_tables_do_what_their_faps_mean():
    from headmodel.adt_eval import compile_adt, fap_values

    scene, pts = load_generic_head()
    adt = adt_mod.read(ADT_PATH)
    fp = feature_point_positions(scene, pts)
    c = compile_adt(adt, scene)
    face = scene.node("Face").points
    chin = int(np.argmin(np.linalg.norm(face - fp["2.1"], axis=1)))
    lid = int(np.argmin(np.linalg.norm(face - fp["3.1"], axis=1)))
    mns, irisd = adt.fapu["MNS0"] / 1024, adt.fapu["IRISD0"] / 1024
    # open_jaw F lowers the chin by F MNS units at the middle border (2.1 is inside a triangle,
    # `chin` is its nearest vertex), less further out, where a rotation's drop falls off
    d = c.deform(fap_values({"open_jaw": 540}))["Face"][chin] - face[chin]
    assert d[1] == pytest.approx(-540 * mns, rel=0.06) and d[2] < 0       # down and back
    # the path bends: the second interval moves the chin further back per unit than the first
    d2 = c.deform(fap_values({"open_jaw": 1080}))["Face"][chin] - face[chin]
    assert (d2[2] - d[2]) < d[2]
    assert d2[1] == pytest.approx(-1080 * mns * 0.85, rel=0.06)
    # the teeth turn with the Jaw Transform by the same angle: chin and teeth stay together
    scene2 = c.apply(scene, fap_values({"open_jaw": 1080}))
    angle = scene2.node("Jaw").rotation[3]
    hinge = scene.node("Jaw").center
    v = fp["2.1"] - hinge
    turned = hinge + np.array([v[0], v[1] * np.cos(angle) - v[2] * np.sin(angle),
                               v[1] * np.sin(angle) + v[2] * np.cos(angle)])
    assert np.linalg.norm(face[chin] + d2 - turned) < 1.5
    # close_t_l_eyelid 1024 brings 3.1 down to about the lower lid, nonlinearly
    half = c.deform(fap_values({19: 512}))["Face"][lid] - face[lid]
    full = c.deform(fap_values({19: 1024}))["Face"][lid] - face[lid]
    assert full[1] == pytest.approx(-1024 * irisd, rel=0.15)
    assert not np.allclose(full, 2 * half, atol=0.05)
    # stretch_l_cornerlip pulls the left corner towards +x (the face's left), never the right side
    s = c.deform(fap_values({6: 300}))["Face"] - face
    assert s[:, 0].max() > 5 and np.abs(s[face[:, 0] < -1]).max() == 0
    # yaw_l_eyeball > 0 turns the left eye's gaze towards +x
    rot = c.transform_fields(fap_values({23: 40000}))["LeftEyeY"]["rotation"]
    assert rot[:3].tolist() == [0, 1, 0] and rot[3] == pytest.approx(0.4)


def _camera():
    from headmodel.render import scene_camera

    scene, pts = load_generic_head()
    return scene_camera(scene, "front", (SIZE, SIZE)), feature_point_positions(scene, pts)


def test_animate_mp4_and_frames_on_the_generic_head(model_dir, stream_file, tmp_path):
    import imageio.v2 as imageio
    import imageio.v3 as iio

    mp4 = tmp_path / "demo.mp4"
    r = CliRunner().invoke(app, ["animate", str(model_dir), "--fap", str(stream_file), "-o", str(mp4),
                                 "--size", str(SIZE), "--backend", "numpy"])
    assert r.exit_code == 0, r.output
    assert imageio.get_reader(mp4).count_frames() == len(FRAMES)

    out = tmp_path / "frames"
    r = CliRunner().invoke(app, ["animate", str(model_dir), "--fap", str(stream_file), "-o", f"{out}/",
                                 "--size", str(SIZE), "--backend", "numpy"])
    assert r.exit_code == 0, r.output
    frames = [iio.imread(out / f"frame_{k:05d}.png").astype(int) for k in range(len(FRAMES))]
    cam, fp = _camera()
    (uv, _) = cam.project(np.stack([fp[k] for k in ("8.1", "3.5", "3.6", "2.1")]))
    upper_lip_row, left_eye, right_eye = uv[0, 1], uv[1], uv[2]

    def changed(k):
        return np.abs(frames[k] - frames[0]).sum(axis=2) > 24

    jaw = changed(1)
    rows, cols = np.nonzero(jaw)
    assert jaw.sum() > 30 and rows.min() >= upper_lip_row - 1      # only below the upper lip
    for k, eye in ((2, left_eye), (3, left_eye)):                     # blink, yaw: left eye only
        rows, cols = np.nonzero(changed(k))
        assert len(rows) > 3
        assert np.abs(rows - eye[1]).max() < 8 and np.abs(cols - eye[0]).max() < 8
        assert np.abs(cols - right_eye[0]).min() > 8
    assert not changed(4).any()                                      # back to neutral exactly
