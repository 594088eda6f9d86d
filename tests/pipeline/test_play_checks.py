"""pose / animate / sheet and the script format: output checks, messages, bounds, labels, textures."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from headmodel.errors import InputError
from headmodel.formats import fap, vrml97
from pipeline.script import parse_script
from helpers.play_cases import SIZE, jaw_stream, run, run_error, tiny_model


@pytest.fixture
def model(tmp_path):
    return tiny_model(tmp_path / "model")


def _script(tmp_path, text="duration 0.3 s\nfps 10\nblink at 0.1 s\n") -> Path:
    p = tmp_path / "s.txt"
    p.write_text(text)
    return p


# -- 1. output checked before any work --------------------------------------------------------
@pytest.fixture
def no_work(monkeypatch):
    import pipeline.demo
    import pipeline.model_dir

    def refuse(*a, **k):
        raise AssertionError("the model was loaded before the output was checked")

    monkeypatch.setattr(pipeline.model_dir, "load_model", refuse)
    monkeypatch.setattr(pipeline.demo, "load_model", refuse)      # the script player's own name


@pytest.mark.parametrize("cmd, target, what", [
    ("pose", "/proc/q.wrl", "cannot write here"),
    ("animate", "/proc/x.mp4", "cannot write here"),
    ("animate", "/proc/fr/", "cannot write here"),
    ("sheet", "/proc/s.png", "cannot write here"),
    ("pose", "{tmp}/d.wrl", "is a folder"),
    ("sheet", "{tmp}/d.png", "is a folder"),
    ("animate-script", "{tmp}/frames/", "is a folder"),     # frames.fap is a folder
])
def test_output_is_checked_before_any_work(model, tmp_path, no_work, cmd, target, what):
    for d in ("d.wrl", "d.png", "frames.fap"):
        (tmp_path / d).mkdir()
    target = target.format(tmp=tmp_path)
    args = {"pose": ["pose", model, "--values", "open_jaw=100"],
            "animate": ["animate", model, "--fap", jaw_stream(tmp_path / "j.fap"), *SIZE],
            "animate-script": ["animate", model, "--script", _script(tmp_path), *SIZE],
            "sheet": ["sheet", model, *SIZE]}[cmd]
    assert what in str(run_error(*args, "-o", target))


def test_unwritable_output_is_one_line_and_exit_2(model):
    p = subprocess.run([sys.executable, "-c", "from pipeline.cli import main; main()", "sheet", str(model),
                        "-o", "/proc/s.png"], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "/proc" in p.stderr


# -- 2. the script's .fap only after the video ---------------------------------------------------
def test_script_fap_is_written_after_the_video(model, tmp_path, monkeypatch):
    from pipeline import player

    s, mp4 = _script(tmp_path), tmp_path / "o.mp4"
    mp4.write_bytes(b"previous")
    real_render, real_write = player.Player.render, fap.write
    calls = {"n": 0}

    def flaky(self, values):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real_render(self, values)

    monkeypatch.setattr(player.Player, "render", flaky)
    assert run("animate", model, "--script", s, "-o", mp4, *SIZE).exit_code != 0
    assert mp4.read_bytes() == b"previous" and not (tmp_path / "o.fap").exists()

    monkeypatch.setattr(player.Player, "render", real_render)
    seen = []
    monkeypatch.setattr(fap, "write", lambda st, p: (seen.append(mp4.read_bytes() != b"previous"),
                                                     real_write(st, p)))
    r = run("animate", model, "--script", s, "-o", mp4, *SIZE)
    assert r.exit_code == 0, r.output
    assert seen == [True] and fap.read(tmp_path / "o.fap").n_frames == 4


# -- 3. script length bounded, late events and empty scripts warned about ------------------------
def test_script_length_is_bounded():
    from pipeline.script import MAX_SCRIPT_S

    with pytest.raises(InputError, match=f"maximum {MAX_SCRIPT_S:g} s") as e:
        parse_script("fps 25\nduration 100000", "s.txt")
    assert "s.txt:2" in str(e.value)
    with pytest.raises(InputError, match="would last") as e:
        parse_script("blink at 1\n\nnod at 5000 s", "s.txt")
    assert "s.txt:3" in str(e.value) and "nod at 5000 s" in str(e.value)
    with pytest.raises(InputError, match="fps must be at most") as e:
        parse_script("fps 100000", "s.txt")
    assert parse_script(f"duration {MAX_SCRIPT_S:g}").duration_s == MAX_SCRIPT_S


def test_late_events_and_empty_scripts_are_warned_about(model, tmp_path):
    from pipeline.script import script_warnings

    sc = parse_script("duration 2\nblink at 1\nnod at 3; turn 0.1 at 2.5\nvisemes from 1.9: PP 0.2 aa 0.2")
    (w,) = script_warnings(sc, "s.txt")
    assert w.startswith("s.txt: 3 statement(s) start after the duration 2 s (line 1)")
    assert "line 3 'nod at 3'" in w and "line 3 'turn 0.1 at 2.5'" in w and "line 4 'visemes" in w
    assert "blink" not in w and "\n" not in w
    assert script_warnings(parse_script("duration 2\nblink at 1")) == []
    assert "no events" in script_warnings(parse_script("duration 2\nfps 10"))[0]
    assert script_warnings(parse_script("duration 2\nblinks")) == []
    r = run("animate", model, "--script", _script(tmp_path, "duration 0.2\nfps 10\nnod at 1 s"),
            "-o", tmp_path / "o.mp4", *SIZE)
    assert r.exit_code == 0, r.output
    assert "headforge: warning:" in r.stderr and "'nod at 1 s'" in r.stderr


# -- 4. head angles are radians, bounded --------------------------------------------------------
def test_head_angles_are_radians_and_bounded():
    import pipeline.script as script_mod
    from pipeline.script import MAX_HEAD_RAD

    doc_nods = [ln for ln in script_mod.__doc__.splitlines() if ln.strip().startswith("nod")]
    assert doc_nods and all("rad" in ln and " AU" not in ln for ln in doc_nods)
    examples = [ln.split("#")[0] for ln in script_mod.__doc__.split("::", 1)[1].split("\n\n")[1].splitlines()]
    parse_script("\n".join(examples))               # the documented grammar parses
    assert parse_script("nod 0.2 at 3 s").nods == [(3.0, 0.2)]
    assert parse_script(f"turn -{MAX_HEAD_RAD:g} at 1").turns == [(1.0, -MAX_HEAD_RAD)]
    for text in ("turn 5 at 0.5", "nod 0.9 at 1", "nod -2 at 1"):
        with pytest.raises(InputError, match="in radians, at most 0.8") as e:
            parse_script("duration 3\n" + text, "s.txt")
        assert "s.txt:2" in str(e.value)


# -- 5. amplitudes far outside the usable range --------------------------------------------------
def test_far_out_of_range_values_warn_but_pose(model, tmp_path):
    from pipeline.pose_values import merge_values, parse_values, range_warnings

    low = lambda text: merge_values(None, parse_values(text)).low
    assert range_warnings(low("open_jaw=1000, 6=-1200, 23=20000, 19=-300")) == []
    (w,) = range_warnings(low("open_jaw=1e9"))
    assert "FAP 3 open_jaw = 1e+09" in w and "0..1080" in w
    assert len(range_warnings(low("open_jaw=-600, 6=1201, 29=1e9"))) == 2     # 29: no range
    assert range_warnings(low("head_yaw=20000, head_pitch=-12000")) == []    # Greta's +-1860 AU: 1 degree
    r = run("pose", model, "--values", "open_jaw=1e9", "-o", tmp_path / "p.wrl")
    assert r.exit_code == 0 and (tmp_path / "p.wrl").is_file()
    assert [ln for ln in r.stderr.splitlines() if "warning" in ln] == [f"headforge: warning: {w}"]


# -- 6. messages on success and a progress bar for sheet -----------------------------------------
def test_commands_say_what_they_wrote(model, tmp_path):
    out = tmp_path / "p.wrl"
    assert f"wrote {out}" in run("pose", model, "--values", "3=10", "-o", out).stderr
    r = run("animate", model, "--fap", jaw_stream(tmp_path / "j.fap", n=2), "-o", tmp_path / "a.mp4", *SIZE)
    assert f"wrote {tmp_path / 'a.mp4'}" in r.stderr
    r = run("animate", model, "--script", _script(tmp_path), "-o", tmp_path / "s.mp4", *SIZE)
    assert f"wrote {tmp_path / 's.mp4'}" in r.stderr and f"wrote {tmp_path / 's.fap'}" in r.stderr
    r = run("sheet", model, "-o", tmp_path / "s.png", *SIZE)
    assert f"wrote {tmp_path / 's.png'}" in r.stderr and "contact sheet" in r.stderr
    assert r.stdout == ""


def test_sheet_reports_progress_over_the_tables(model):
    from pipeline.commands_play import contact_sheet_image
    from pipeline.model_dir import load_model

    scene, adt, base, _ = load_model(model)
    seen = []

    def progress(items, total):
        for x in items:
            seen.append(total)
            yield x

    contact_sheet_image(scene, adt, base_dir=base, backend="numpy", size=(32, 32), progress=progress)
    assert seen == [4] * 4


# -- 7. tile labels fit their tiles ------------------------------------------------------------
@pytest.mark.parametrize("tile", [48, 64, 96, 128, 160])
def test_sheet_labels_fit_inside_their_tiles(tile):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from headmodel._annotate import LABEL_INSET_PX, LABEL_PAD_PT, fitted_labels

    labels, size = fitted_labels(["neutral", "6 stretch_l_cornerlip = -600", "48 head_pitch = -186000"],
                                 tile, tile)
    assert size >= (5.0 if tile >= 96 else 2.0)
    # drawn as headmodel._annotate.contact_sheet draws them, box and all
    fig = Figure(figsize=(tile / 100, tile / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, tile), ax.set_ylim(tile, 0), ax.axis("off")
    for text in labels:
        t = ax.text(LABEL_INSET_PX, LABEL_INSET_PX, text, ha="left", va="top", fontsize=size,
                    bbox=dict(facecolor="white", alpha=0.75, edgecolor="none", pad=LABEL_PAD_PT))
        canvas.draw()
        box = t.get_bbox_patch().get_window_extent(canvas.get_renderer())
        assert box.x1 <= tile and box.y0 >= tile * 0.4, (text, size, box)
        t.remove()


# -- 8. a posed scene elsewhere keeps its textures -------------------------------------------
def test_posed_scene_elsewhere_finds_its_textures(model, tmp_path):
    import imageio.v3 as iio

    scene = vrml97.read(model / "tiny.wrl")
    shapes = [s for s, _ in scene.shapes()]
    shapes[0].appearance.texture_url = "tiny_skin.png"
    shapes[1].appearance.texture_url = "http://example.org/eye.png"
    vrml97.write(scene, model / "tiny.wrl")
    iio.imwrite(model / "tiny_skin.png", np.full((4, 4, 3), 200, np.uint8))
    out = tmp_path / "elsewhere" / "deep" / "q.wrl"
    r = run("pose", model, "--values", "3=10", "-o", out)
    assert r.exit_code == 0, r.output
    urls = [s.appearance.texture_url for s, _ in vrml97.read(out).shapes()]
    assert urls == ["../../model/tiny_skin.png", "http://example.org/eye.png"]
    assert (out.parent / urls[0]).resolve() == (model / "tiny_skin.png").resolve()
    absolute = str(model / "tiny_skin.png")
    shapes[0].appearance.texture_url = absolute
    vrml97.write(scene, model / "tiny.wrl")
    assert run("pose", model, "--values", "3=10", "-o", out).exit_code == 0
    assert vrml97.read(out).shapes()[0][0].appearance.texture_url == absolute
    # beside the model a relative url stays as it is
    shapes[0].appearance.texture_url = "tiny_skin.png"
    vrml97.write(scene, model / "tiny.wrl")
    assert run("pose", model, "--values", "3=10", "-o", model / "p.wrl").exit_code == 0
    assert vrml97.read(model / "p.wrl").shapes()[0][0].appearance.texture_url == "tiny_skin.png"


def test_the_demo_writes_its_stream_after_the_video(model, tmp_path, monkeypatch):
    from pipeline import demo
    from pipeline.demo import animate_script

    video = tmp_path / "demo.mp4"
    text = "duration 0.3 s\nfps 10\nblink at 0.1 s\n"

    def cut(*a, **k):
        raise KeyboardInterrupt

    real = demo.write_mp4
    monkeypatch.setattr(demo, "write_mp4", cut)         # where the demo looks it up
    with pytest.raises(KeyboardInterrupt):
        animate_script(model, text, video, size=32, backend="numpy", log=lambda *_: None)
    assert not video.exists() and not video.with_suffix(".fap").exists()
    monkeypatch.setattr(demo, "write_mp4", real)
    animate_script(model, text, video, size=32, backend="numpy", log=lambda *_: None)
    assert video.is_file() and fap.read(video.with_suffix(".fap")).n_frames == 4
