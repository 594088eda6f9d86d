"""headforge pose / animate / sheet on a tiny hand-built model, plus --values and model dirs."""

import subprocess
import sys

import numpy as np
import pytest

from headmodel.adt import MeshTable, ParameterTable, TransformTable
from headmodel.errors import InputError
from headmodel.formats import vrml97
from pipeline.model_dir import load_model, model_files
from pipeline.pose_values import parse_values
from helpers.play_cases import SIZE, jaw_stream, run, run_error, tiny_model


@pytest.fixture
def model(tmp_path):
    return tiny_model(tmp_path / "model")


# -- pose -----------------------------------------------------------------------------------
def test_pose_values_moves_the_table_vertices(model, tmp_path):
    out = tmp_path / "posed.wrl"
    r = run("pose", model, "--values", "open_jaw=768, yaw_l_eyeball=20000", "-o", out)
    assert r.exit_code == 0, r.output
    neutral, posed = vrml97.read(model / "tiny.wrl"), vrml97.read(out)
    d = posed.node("Face").points - neutral.node("Face").points
    low = neutral.node("Face").points[:, 1] < 0
    # 512 * (-1) + 256 * (-0.5) FAP units of MNS0/1024 = 20/1024 mm
    np.testing.assert_allclose(d[low, 1], -(512 + 128) * 20 / 1024)
    assert np.abs(d[~low]).max() == 0
    np.testing.assert_allclose(posed.node("LeftEyeY").rotation, [0, 1, 0, 0.2])


def test_pose_from_fap_frame_equals_values(model, tmp_path):
    f = jaw_stream(tmp_path / "j.fap")
    assert run("pose", model, "--fap", f, "--frame", 2, "-o", tmp_path / "a.wrl").exit_code == 0
    assert run("pose", model, "--values", "3=512,23=15000", "-o", tmp_path / "b.wrl").exit_code == 0
    a, b = vrml97.read(tmp_path / "a.wrl"), vrml97.read(tmp_path / "b.wrl")
    np.testing.assert_allclose(a.node("Face").points, b.node("Face").points)
    np.testing.assert_allclose(a.node("LeftEyeY").rotation, b.node("LeftEyeY").rotation)


def test_pose_viseme_and_values_on_top_of_a_frame(model, tmp_path):
    f = jaw_stream(tmp_path / "j.fap")
    out = tmp_path / "v.wrl"
    assert run("pose", model, "--fap", f, "--frame", 0, "--values", "viseme=aa", "-o", out).exit_code == 0
    d = vrml97.read(out).node("Face").points - vrml97.read(model / "tiny.wrl").node("Face").points
    assert np.isclose(d[:, 1].min(), -63 * 0.2)            # visemes: FAPU 1


@pytest.mark.parametrize("args, what", [
    (["--values", "open_jawz=3"], "unknown FAP 'open_jawz'"),
    (["--values", "open_jaw"], "expected NAME=VALUE"),
    (["--values", "open_jaw=wide"], "expected a number"),
    (["--values", "3=1,open_jaw=2"], "given twice"),
    (["--values", "viseme=zz"], "unknown viseme"),
    (["--values", "expression=joy:99"], "intensity 0..63"),
    (["--fap", "nope.fap"], "FAP file not found"),
    ([], "give --values"),
    (["--frame", "1", "--values", "3=1"], "--frame needs --fap"),
])
def test_pose_errors(model, tmp_path, args, what):
    e = run_error("pose", model, *args, "-o", tmp_path / "p.wrl")
    assert what in str(e)
    assert not (tmp_path / "p.wrl").exists()


def test_pose_frame_out_of_range_names_the_range(model, tmp_path):
    f = jaw_stream(tmp_path / "j.fap")
    e = run_error("pose", model, "--fap", f, "--frame", 5, "-o", tmp_path / "p.wrl")
    assert "--frame 5 is out of range: the stream has frames 0..4" in str(e) and e.path == f


def test_cli_prints_one_line_and_exits_2(model, tmp_path):
    p = subprocess.run([sys.executable, "-c", "from pipeline.cli import main; main()", "pose", str(model), "--values",
                        "smile=3", "-o", str(tmp_path / "p.wrl")], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "unknown FAP 'smile'" in p.stderr


# -- animate ---------------------------------------------------------------------------------
def test_animate_mp4_frame_count_and_rate(model, tmp_path):
    import imageio.v2 as imageio

    f = jaw_stream(tmp_path / "j.fap", n=7)
    out = tmp_path / "o.mp4"
    r = run("animate", model, "--fap", f, "-o", out, "--size", "65x48", "--backend", "numpy")
    assert r.exit_code == 0, r.output
    reader = imageio.get_reader(out)
    assert reader.count_frames() == 7
    assert reader.get_meta_data()["fps"] == 10 and reader.get_meta_data()["size"] == (66, 48)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_animate_png_frames_change_where_the_table_moves(model, tmp_path):
    import imageio.v3 as iio

    f = jaw_stream(tmp_path / "j.fap", n=3)
    out = tmp_path / "frames"
    assert run("animate", model, "--fap", f, "-o", f"{out}/", *SIZE).exit_code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    a, b = (iio.imread(out / n).astype(int) for n in (names[0], names[2]))
    changed = np.abs(a - b).sum(axis=2) > 30
    rows = np.flatnonzero(changed.any(axis=1))
    assert changed.sum() > 20
    assert rows.max() > 40          # the chin edge drops into the lower part of the picture


def test_animate_replaces_a_frames_folder_but_not_other_folders(model, tmp_path):
    f = jaw_stream(tmp_path / "j.fap", n=2)
    out = tmp_path / "frames"
    out.mkdir()
    (out / "frame_00009.png").write_bytes(b"old")
    assert run("animate", model, "--fap", f, "-o", out, *SIZE).exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == ["frame_00000.png", "frame_00001.png"]
    (out / "notes.txt").write_text("mine")
    assert "holds files other than" in str(run_error("animate", model, "--fap", f, "-o", out, *SIZE))


def test_animate_interrupted_leaves_the_previous_output(model, tmp_path, monkeypatch):
    from pipeline import player

    f = jaw_stream(tmp_path / "j.fap", n=4)
    mp4, frames = tmp_path / "o.mp4", tmp_path / "frames"
    mp4.write_bytes(b"previous")
    calls = {"n": 0}
    real = player.Player.render

    def flaky(self, values):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, values)

    monkeypatch.setattr(player.Player, "render", flaky)
    for target in (mp4, f"{frames}/"):
        calls["n"] = 0
        r = run("animate", model, "--fap", f, "-o", target, *SIZE)
        assert r.exit_code != 0
    assert mp4.read_bytes() == b"previous" and not frames.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["j.fap", "model", "o.mp4"]


@pytest.mark.parametrize("args, what", [
    (["-o", "x.gif"], "-o must be a .mp4 file or a folder"),
    (["--view", "top"], "--view must be one of front, three_quarter, side"),
    (["--size", "big"], "--size must be N or WxH"),
    (["--backend", "vulkan"], "--backend must be one of"),
    (["--missing", "guess"], "--missing must be one of"),
])
def test_animate_option_errors(model, tmp_path, args, what):
    f = jaw_stream(tmp_path / "j.fap", n=2)
    base = {"-o": str(tmp_path / "o.mp4")}
    opts = dict(zip(args[::2], args[1::2]))
    base.update(opts)
    if base["-o"] == "x.gif":
        base["-o"] = str(tmp_path / "x.gif")
    flat = [x for kv in base.items() for x in kv]
    assert what in str(run_error("animate", model, "--fap", f, *flat))


def test_animate_empty_stream(model, tmp_path):
    f = tmp_path / "e.fap"
    f.write_text("2.1 e 25 0\n")
    assert "no frames" in str(run_error("animate", model, "--fap", f, "-o", tmp_path / "o.mp4"))


# -- sheet -------------------------------------------------------------------------------------
def test_sheet_grid_of_every_table(model, tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "sheet.png"
    r = run("sheet", model, "-o", out, "--size", "48", "--backend", "numpy")
    assert r.exit_code == 0, r.output
    img = iio.imread(out)
    assert img.shape[:2] == (48, 4 * 3 * 48)            # 4 tables x (neutral, min, max), one row
    r = run("sheet", model, "-o", out, "--size", "48", "--backend", "numpy", "--per-row", "3")
    assert r.exit_code == 0, r.output
    img = iio.imread(out)
    assert img.shape[:2] == (2 * 48, 3 * 3 * 48)        # 3 tables, then 1 and a blank rest
    # below the labels (which may run past a 48-pixel tile): the 4th table, then blank
    assert img[72:, 3 * 48 + 2:].min() >= 250 and img[72:, :3 * 48].min() < 240
    r = run("sheet", model, "-o", out, "--size", "48", "--backend", "numpy", "--per-row", "1")
    assert iio.imread(out).shape[:2] == (4 * 48, 3 * 48)
    assert run("sheet", model, "-o", out, "--per-row", "0").exit_code == 2


def test_sheet_ranges():
    from pipeline.sheet_ranges import amplitude_range

    assert amplitude_range(ParameterTable(6, meshes=[MeshTable("F", [-600, 0, 600], [], [])])) == (-600, 600)
    assert amplitude_range(ParameterTable(23, transforms=[TransformTable("E", "rotation", [0, 1, 0, 0])])) \
        == (-153600, 153600)                           # FAP table's usable range
    assert amplitude_range(ParameterTable(2, "joy", transforms=[TransformTable("E", "rotation", [0, 1, 0, 0])])) \
        == (0, 63)


def test_sheet_shows_half_the_maximum_where_the_range_starts_at_0():
    from headmodel.adt import ADT
    from pipeline.sheet_ranges import table_extremes

    adt = ADT({}, tables=[ParameterTable(3, meshes=[MeshTable("F", [0, 540, 1080], [], [])]),
                      ParameterTable(6, meshes=[MeshTable("F", [-600, 0, 600], [], [])]),
                      ParameterTable(1, "aa", transforms=[TransformTable("E", "rotation", [0, 1, 0, 0])])])
    (l3, lo3, hi3), (_, lo6, hi6), (l1, lo1, hi1) = table_extremes(adt)
    assert (lo3[0], hi3[0]) == (540, 1080)
    assert (lo6[0], hi6[0]) == (-600, 600)
    assert l1 == "1 viseme aa" and (lo1[0], hi1[0]) == (32, 63)


# -- --values syntax ---------------------------------------------------------------------------
def test_values_syntax():
    assert parse_values("open_jaw=512, 19=-30.5") == {3: 512.0, 19: -30.5}
    assert parse_values(["viseme=aa", "expression=joy:40"]) == {"viseme": (10, 0, 63),
                                                              "expression": (1, 40, 0, 0)}
    assert parse_values("viseme=aa:ih")["viseme"] == (10, 12, 32)
    assert parse_values("viseme=viseme_aa:ih:20")["viseme"] == (10, 12, 20)
    assert parse_values("expression=joy:40:surprise:20")["expression"] == (1, 40, 6, 20)
    assert parse_values("expression=fear")["expression"] == (4, 63, 0, 0)
    assert parse_values("joy=30") == {"expression": (1, 30, 0, 0)}
    assert parse_values("aa=50") == {"viseme": (10, 0, 50)}
    assert parse_values("stretch_l_corner=10") == {6: 10.0}     # BIFS spelling
    assert parse_values("") == {}


# -- model directories -------------------------------------------------------------------------
def test_model_dir_forms(model):
    assert model_files(model)[2] == "tiny"
    assert model_files(model / "tiny.wrl") == model_files(model / "tiny.adt") == model_files(model)
    scene, adt, base, name = load_model(model)
    assert name == "tiny" and base == model and len(adt.tables) == 4 and scene.node("Face")


def test_model_dir_errors(model, tmp_path):
    with pytest.raises(InputError, match="no such model"):
        model_files(tmp_path / "none")
    (model / "tiny.adt").rename(model / "other.adt")
    with pytest.raises(InputError, match="tiny.adt is missing beside it"):
        model_files(model / "tiny.wrl")
    with pytest.raises(InputError, match=r"expected <name>.wrl with <name>.adt \(found tiny.wrl\)"):
        model_files(model)
    (model / "x.fdt.wrl").write_text("")
    with pytest.raises(InputError, match="FaceDefTables export"):
        model_files(model / "x.fdt.wrl")
    tiny_model(tmp_path / "two", "a"), tiny_model(tmp_path / "two", "b")
    with pytest.raises(InputError, match="several models"):
        model_files(tmp_path / "two")


def test_model_whose_adt_does_not_fit_the_scene(model):
    text = (model / "tiny.adt").read_text().replace("Transform: LeftEyeY", "Transform: RightEyeY")
    (model / "tiny.adt").write_text(text)
    with pytest.raises(InputError, match="no Transform DEF 'RightEyeY'"):
        load_model(model)
