"""Temporaries carry their owner's process id; a run removes the ones killed runs left
(kill -9), never a live process's; SIGTERM and SIGINT remove a command's own on the way out."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from headmodel.atomic import atomic_dir, atomic_write_text
from headmodel.formats import fap
from headmodel.formats.fap import FAPStream
from headmodel.temp_names import owner_of, remove_stale, temp_prefix

from helpers.play_cases import tiny_model

KILLED_BUILD = """
import os, signal, sys
from headmodel.atomic import atomic_dir
with atomic_dir(sys.argv[1]) as tmp:
    (tmp / "example.wrl").write_bytes(b"x" * 100_000)      # the write phase, half done
    os.kill(os.getpid(), signal.SIGKILL)
"""


def _hidden(folder: Path, name: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(f".{name}."))


def _previous_model(out: Path) -> None:
    out.mkdir(parents=True)
    (out / "metrics.json").write_text('{"subject": "example"}\n')
    (out / "example.wrl").write_text("previous\n")


def test_kill_9_in_the_write_phase_leaves_an_owned_temporary_the_next_run_removes(tmp_path):
    out = tmp_path / "model"
    _previous_model(out)
    for _ in range(3):
        p = subprocess.run([sys.executable, "-c", KILLED_BUILD, str(out)], capture_output=True)
        assert p.returncode == -signal.SIGKILL
    left = _hidden(tmp_path, "model")
    # each killed run removed the one before it: they do not pile up
    assert len(left) == 1 and owner_of(left[0], "model") is not None, left
    assert (out / "example.wrl").read_text() == "previous\n"          # the last good model stays
    with atomic_dir(out) as tmp:
        (tmp / "metrics.json").write_text("{}\n")
    assert _hidden(tmp_path, "model") == []
    assert (out / "metrics.json").read_text() == "{}\n"


def test_a_live_process_temporary_is_left_alone(tmp_path):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = tmp_path / f".model.{temp_prefix('model').split('.')[2].rsplit('-', 1)[0]}-{sleeper.pid}.abc"
        live.mkdir()
        assert owner_of(live.name, "model")[1] == sleeper.pid
        assert remove_stale(tmp_path / "model") == []
        assert live.is_dir()
    finally:
        sleeper.kill()
        sleeper.wait()
    assert remove_stale(tmp_path / "model") == [live]


def test_names_not_ours_are_never_touched(tmp_path):
    for name in (".model.abcdefgh", ".model.notes", "model.bak", ".model.otherhost-1.x"):
        (tmp_path / name).mkdir()
    assert remove_stale(tmp_path / "model") == []
    assert len(list(tmp_path.iterdir())) == 4


def test_a_swap_killed_between_its_renames_puts_the_previous_model_back(tmp_path):
    """kill -9 after the old folder was moved aside and before the new one was renamed in:
    the model folder is missing; the next run restores the last good one."""
    out = tmp_path / "model"
    host = temp_prefix(out).split(".")[2].rsplit("-", 1)[0]
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    aside = tmp_path / f".model.old.{host}-{dead}.q1w2e3"
    _previous_model(aside)
    remove_stale(out)
    assert (out / "example.wrl").read_text() == "previous\n" and not aside.exists()


def test_a_killed_file_write_is_swept_by_the_next_write(tmp_path):
    out = tmp_path / "posed.wrl"
    code = textwrap.dedent(f"""
        import os, signal
        from headmodel.atomic import atomic_path
        with atomic_path({str(out)!r}) as tmp:
            tmp.write_text("half")
            os.kill(os.getpid(), signal.SIGKILL)
    """)
    subprocess.run([sys.executable, "-c", code])
    assert len(_hidden(tmp_path, "posed.wrl")) == 1
    atomic_write_text(out, "whole\n")
    assert _hidden(tmp_path, "posed.wrl") == [] and out.read_text() == "whole\n"


# -- signals: the command's own temporaries go with it -----------------------------------------

def _long_stream(path: Path, n: int = 3000) -> Path:
    s = FAPStream.empty(n, fps=25, name="jaw")
    s.values[:, 2] = 512 + 512 * np.sin(np.linspace(0, 60, n))
    fap.write(s, path)
    return path


def _interruptible() -> None:
    """A test run in the background (``make test &``, CI) has SIGINT ignored, and a child
    inherits that, so Ctrl-C is made deliverable again the way a terminal delivers it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig, status, word", [(signal.SIGTERM, 143, "terminated by SIGTERM"),
                                               (signal.SIGINT, 130, "interrupted")])
@pytest.mark.parametrize("target", ["out.mp4", "frames"])
def test_animate_stopped_by_a_signal_leaves_nothing(tmp_path, sig, status, word, target):
    model = tiny_model(tmp_path / "model")
    out = tmp_path / target
    p = subprocess.Popen([sys.executable, "-m", "pipeline", "animate", str(model), "--fap",
                          str(_long_stream(tmp_path / "jaw.fap")), "-o", str(out), "--size", "64",
                          "--backend", "numpy"], stderr=subprocess.PIPE, text=True,
                         preexec_fn=_interruptible)
    deadline = time.monotonic() + 60
    while not _hidden(tmp_path, target) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    assert _hidden(tmp_path, target), "the temporary never appeared"
    time.sleep(0.5)                                            # well inside the frame loop
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == status, err
    assert f"headforge: {word}" in err.splitlines(), err      # (the progress line may follow)
    assert "Traceback" not in err
    assert _hidden(tmp_path, target) == [] and not out.exists()
