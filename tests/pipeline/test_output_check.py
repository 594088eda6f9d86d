"""pipeline.output_check and the commands that use it: a bad -o is refused before any work,
in one line with exit 2, and a rebuild never sweeps away the user's own files."""

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from headmodel.errors import InputError
from headmodel.resources import package_data_dir
from pipeline.cli import app
from pipeline.output_check import (check_backend, check_model_dir, check_output_dir, check_output_file,
                                   kept_files)

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")
UNWRITABLE = Path("/proc/headforge-test")       # refuses new files even for root


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)


def test_an_output_file_needs_a_writable_folder_and_its_suffix(tmp_path):
    assert check_output_file(tmp_path / "new" / "deeper" / "x.png", (".png",)) == tmp_path / "new" / "deeper" / "x.png"
    assert not (tmp_path / "new").exists()               # checking makes nothing
    with pytest.raises(InputError, match="refuses new files|not writable"):
        check_output_file(UNWRITABLE / "x.png")
    (tmp_path / "d.png").mkdir()
    with pytest.raises(InputError, match="is a folder"):
        check_output_file(tmp_path / "d.png")
    with pytest.raises(InputError, match=r"ending in \.mp4"):
        check_output_file(tmp_path / "x.avi", (".mp4",))
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        check_output_file(tmp_path / "f" / "x.png")


def test_an_output_folder_is_not_a_file_nor_the_working_folder(tmp_path, monkeypatch):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file"):
        check_output_dir(tmp_path / "f")
    monkeypatch.chdir(tmp_path)
    for here in (".", tmp_path, tmp_path.parent):
        with pytest.raises(InputError, match="working folder"):
            check_output_dir(here)
        assert check_output_dir(here, replaced=False) == Path(here)   # a root only added to
    assert check_output_dir("out/model") == Path("out/model")


def test_the_write_probe_is_safe_from_several_threads(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda k: check_output_dir(tmp_path / f"m{k}"), range(32)))
    assert got == [tmp_path / f"m{k}" for k in range(32)] and list(tmp_path.iterdir()) == []


def test_a_model_folder_of_someone_elses_files_is_refused_and_a_model_is_replaced(tmp_path):
    check_model_dir(tmp_path / "new")
    (tmp_path / "empty").mkdir()
    check_model_dir(tmp_path / "empty")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("important")
    with pytest.raises(InputError, match=r"not a HeadForge model \(notes.txt\); refusing"):
        check_model_dir(mine)
    (mine / "metrics.json").write_text(json.dumps({"subject": "ann"}))
    for f in ("ann.wrl", "ann.adt", "ann.fdt.wrl", "ann_skin.png", "report.html", "pose_joy.png", "sheet.png",
              "evaluation.json", "evaluation_heatmap.png", ".mine.abc123", ".headforge-probe-x"):
        (mine / f).write_text("")
    for f in ("posed.wrl", "ann_smile.wrl", "ann.happy.wrl", ".gitignore"):
        (mine / f).write_text("")
    assert check_model_dir(mine) == mine
    assert [p.name for p in kept_files(mine)] == [".gitignore", "ann.happy.wrl", "ann_smile.wrl", "notes.txt",
                                                  "posed.wrl"]
    dots = tmp_path / "dots"
    dots.mkdir()
    (dots / ".DS_Store").write_text("")
    assert check_model_dir(dots) == dots                  # only hidden files: as good as empty


def test_a_rebuild_carries_the_users_files_into_the_new_model(tmp_path):
    from pipeline.build import _carry_kept

    old, new = tmp_path / "model", tmp_path / ".model.tmp"
    old.mkdir()
    new.mkdir()
    (old / "metrics.json").write_text(json.dumps({"subject": "ann"}))
    (old / "ann.wrl").write_text("old model")
    (old / "notes.txt").write_text("important")
    (old / "poses").mkdir()
    (old / "poses" / "a.wrl").write_text("posed")
    (tmp_path / "dataset").mkdir()
    (old / "data").symlink_to(tmp_path / "dataset")
    (new / "ann.wrl").write_text("new model")
    said = []
    _carry_kept(old, new, said.append)
    assert (new / "notes.txt").read_text() == "important" and (new / "poses" / "a.wrl").read_text() == "posed"
    assert (new / "ann.wrl").read_text() == "new model" and (old / "notes.txt").exists()
    assert (new / "data").is_symlink() and os.readlink(new / "data") == str(tmp_path / "dataset")
    assert said == [f"kept 3 of your files in {old}: data, notes.txt, poses"]


def test_a_bad_backend_is_named():
    assert check_backend("numpy") == "numpy"
    with pytest.raises(InputError, match="--backend must be one of"):
        check_backend("bogus")


def refused(r, reason: str) -> bool:
    """The command raised InputError (the real entry point prints it in one line, exit 2)."""
    import re

    return isinstance(r.exception, InputError) and re.search(reason, str(r.exception)) is not None


@pytest.mark.parametrize("command", ["fit", "build"])
def test_fit_and_build_refuse_a_bad_output_before_fitting(command, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("important")
    assert refused(run(command, EXAMPLE, "-o", UNWRITABLE, "--backend", "numpy"), "refuses new files|not writable")
    assert refused(run(command, EXAMPLE, "-o", mine, "--backend", "numpy"), "refusing to replace it")
    assert refused(run(command, EXAMPLE, "-o", tmp_path / "m", "--backend", "bogus"), "--backend must be")
    assert (mine / "notes.txt").read_text() == "important" and not (tmp_path / "m").exists()


def test_batch_and_synth_name_a_bad_folder(tmp_path):
    assert refused(run("batch", tmp_path / "nothere", "-o", tmp_path / "o"), "no such folder")
    r = run("batch", EXAMPLE.parent, "-o", tmp_path / "o", "--workers", "0")
    assert r.exit_code == 2 and not (tmp_path / "o").exists()         # typer's own range check
    assert refused(run("synth", "-n", "1", "-o", UNWRITABLE), "refuses new files|not writable")


def test_the_command_line_prints_one_line_errors_and_warnings():
    import subprocess
    import sys

    exe = [sys.executable, "-c", "import sys; from pipeline.cli import main; sys.argv[0] = 'headforge'; main()"]
    env = dict(os.environ)
    r = subprocess.run(exe + ["fit", str(EXAMPLE), "-o", str(UNWRITABLE)], capture_output=True, text=True, env=env)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("headforge: error: ")
    r = subprocess.run(exe + ["--version"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and r.stdout.startswith("headforge ")
    for args, said in ((["sheet", "m", "-o", "s.png", "--per-row", "0"], "Invalid value for '--per-row'"),
                       (["show"], "Missing argument 'model'"), (["bogus"], "No such command 'bogus'")):
        r = subprocess.run(exe + args, capture_output=True, text=True, env=env)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert r.stderr.startswith(f"headforge: error: {said}") and "--help)" in r.stderr
    r = subprocess.run(exe, capture_output=True, text=True, env=env)          # no command: the help
    assert "Usage: headforge" in r.stdout + r.stderr
    crash = [sys.executable, "-c", "import sys, typer; from pipeline.cli import app, main\n"
             "@app.command()\ndef boom():\n    raise RuntimeError('a bug')\n"
             "@app.command()\ndef stop():\n    raise typer.Abort()\n"
             "sys.argv[0] = 'headforge'; main()"]
    r = subprocess.run(crash + ["boom"], capture_output=True, text=True, env=env)
    assert r.returncode == 1 and "RuntimeError: a bug" in r.stderr and "AttributeError" not in r.stderr
    r = subprocess.run(crash + ["stop"], capture_output=True, text=True, env=env)
    assert r.returncode == 1 and r.stderr == "headforge: aborted\n"


def test_a_warning_is_one_line_without_its_source(capsys):
    from pipeline.cli import _one_line_warning

    _one_line_warning(UserWarning("talk.fap:1: header says 500 frames"), UserWarning, "/x/fap.py", 172)
    assert capsys.readouterr().err == "headforge: warning: talk.fap:1: header says 500 frames\n"
    _one_line_warning(RuntimeWarning("invalid value encountered in divide"), RuntimeWarning, "/x/a.py", 9)
    assert capsys.readouterr().err == ("headforge: warning: invalid value encountered in divide "
                                       "(RuntimeWarning, /x/a.py:9)\n")


def test_a_truncated_capture_is_named_before_the_fit(tmp_path, monkeypatch):
    import shutil

    import pipeline.build

    def no_fit(*a, **k):
        raise AssertionError("the fit started before the captures were checked")

    monkeypatch.setattr(pipeline.build, "fit_neutral", no_fit)      # where the build looks it up
    subject = tmp_path / "subject"
    shutil.copytree(EXAMPLE, subject, ignore=shutil.ignore_patterns("truth"))
    victim = sorted((subject / "captures").glob("*.obj"))[0]
    victim.write_bytes(victim.read_bytes()[:3000])
    r = run("build", subject, "-o", tmp_path / "m", "--backend", "numpy")
    assert refused(r, rf"{victim.name}: node Face: \d+ vertices, the model's Face has \d+")
    assert not (tmp_path / "m").exists()
