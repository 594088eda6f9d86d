"""`headforge show`: model lookup, one view, the 2 x 2 contact sheet, and refusals."""

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from headmodel import render
from headmodel.errors import InputError
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform, polygons_from_faces


def head_scene():
    """A textureless 'head': a sphere Face and a blue eye on the face's left (+x)."""
    def ifs(name, radius, subdivisions):
        s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
        return IndexedFaceSet(name, np.asarray(s.vertices), *polygons_from_faces(np.asarray(s.faces)))

    return Scene(roots=[Transform("Head", children=[
        Shape("FaceShape", ifs("Face", 90.0, 3), Appearance(diffuse_color=(0.9, 0.7, 0.6))),
        Transform("LeftEyeX", translation=[40, 20, 75],
                  children=[Shape("EyeShape", ifs("LeftEye", 10.0, 1),
                                  Appearance(diffuse_color=(0.1, 0.2, 0.9)))]),
    ])])


def write_model(tmp_path) -> Path:
    from headmodel.formats import vrml97

    d = tmp_path / "alice"
    d.mkdir()
    vrml97.write(head_scene(), d / "alice.wrl")
    return d


def invoke(args):
    from pipeline.cli import app

    return CliRunner().invoke(app, args)


def test_show_writes_one_view_and_a_contact_sheet(tmp_path):
    d = write_model(tmp_path)
    r = invoke(["show", str(d), "-o", str(tmp_path / "f.png"), "--size", "64", "--backend", "numpy"])
    assert r.exit_code == 0, r.output
    img = iio.imread(tmp_path / "f.png")
    np.testing.assert_array_equal(img, render.render_scene(head_scene(), "front", (64, 64), backend="numpy"))
    r = invoke(["show", str(d / "alice.wrl"), "-o", str(tmp_path / "all.png"), "--view", "all",
                "--size", "64", "--backend", "numpy"])
    assert r.exit_code == 0, r.output
    sheet = iio.imread(tmp_path / "all.png")
    assert sheet.shape[1] == 128 and sheet.shape[0] > 128          # 2 x 2 tiles under a title


@pytest.mark.parametrize("case", ["missing", "not_a_model", "empty_dir", "bad_view", "not_png"])
def test_show_refuses_bad_input(tmp_path, case):
    d = write_model(tmp_path)
    (tmp_path / "scan.ply").write_text("ply\n")
    (tmp_path / "empty").mkdir()
    model, out, extra = {
        "missing": (tmp_path / "nope.wrl", "o.png", []),
        "not_a_model": (tmp_path / "scan.ply", "o.png", []),
        "empty_dir": (tmp_path / "empty", "o.png", []),
        "bad_view": (d, "o.png", ["--view", "left"]),
        "not_png": (d, "o.jpg", []),
    }[case]
    r = invoke(["show", str(model), "-o", str(tmp_path / out), "--backend", "numpy", *extra])
    assert isinstance(r.exception, InputError), r.output
    assert not (tmp_path / out).exists()


def test_show_error_is_one_line_and_exit_2(tmp_path):
    headforge = Path(sys.executable).parent / "headforge"
    p = subprocess.run([str(headforge), "show", str(tmp_path / "x.wrl"),
                        "-o", str(tmp_path / "o.png")], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [f"headforge: error: {tmp_path / 'x.wrl'}: no such file or directory"]


@pytest.mark.parametrize("case", ["folder", "proc"])
def test_show_checks_its_output_before_drawing(tmp_path, case, monkeypatch):
    d = write_model(tmp_path)
    out = {"folder": tmp_path / "d.png", "proc": Path("/proc/d.png")}[case]
    if case == "folder":
        out.mkdir()
    drawn = []
    monkeypatch.setattr("pipeline.commands_model.model_picture", lambda *a, **k: drawn.append(1))
    r = invoke(["show", str(d), "-o", str(out), "--size", "32", "--backend", "numpy"])
    assert isinstance(r.exception, InputError), (r.output, r.exception)
    assert str(out) in str(r.exception) and not drawn
    if case == "folder":
        headforge = Path(sys.executable).parent / "headforge"
        p = subprocess.run([str(headforge), "show", str(d), "-o", str(out)], capture_output=True, text=True)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert p.stderr.startswith("headforge: error: ") and "folder" in p.stderr
