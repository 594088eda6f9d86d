"""A full disk (a small tmpfs, filled) while a command writes: one line naming the output and
"No space left on device", exit 2, no traceback, the previous output intact, no temporary
left.  Needs root to mount the tmpfs (CI runs as root); skipped, saying so, otherwise."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from headmodel.formats import fap
from headmodel.formats.fap import FAPStream

from helpers.play_cases import tiny_model
from helpers.tmpfs import mounted_tmpfs
from headmodel.resources import package_data_dir

EXAMPLE = package_data_dir("pipeline", "data", "examples") / "example"


@pytest.fixture
def full_disk(tmp_path):
    """(mount point, leave(n_bytes)): a 2 MB tmpfs; ``leave(n)`` fills it up to n free bytes."""
    with mounted_tmpfs(tmp_path, "2m", "to fill") as mnt:
        def leave(n_bytes: int) -> None:
            filler = mnt / "filler"
            fd = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
            try:
                for chunk in (65536, 4096, 1):
                    while True:
                        try:
                            os.write(fd, b"\0" * chunk)
                        except OSError:
                            break
            finally:
                os.close(fd)
            size = filler.stat().st_size
            os.truncate(filler, max(0, size - n_bytes))

        yield mnt, leave


def _headforge(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def _one_line_no_space(p: subprocess.CompletedProcess, output: Path) -> str:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("headforge: error")]
    assert len(errors) == 1, p.stderr
    # the output, or the file inside the output folder that did not fit
    assert re.match(rf"headforge: error: {re.escape(str(output))}(/[^/: ]+)?: No space left on device", errors[0]), \
        p.stderr
    return errors[0]


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_pose_on_a_full_disk_keeps_the_previous_file(tmp_path, full_disk):
    mnt, leave = full_disk
    model = tiny_model(tmp_path / "model")
    out = mnt / "posed.wrl"
    assert _headforge("pose", model, "--values", "open_jaw=100", "-o", out).returncode == 0
    before = out.read_bytes()
    leave(0)
    p = _headforge("pose", model, "--values", "open_jaw=900", "-o", out)
    _one_line_no_space(p, out)
    assert out.read_bytes() == before and _hidden(mnt) == []


def test_show_on_a_full_disk(tmp_path, full_disk):
    mnt, leave = full_disk
    model = tiny_model(tmp_path / "model")
    leave(2048)
    out = mnt / "head.png"
    _one_line_no_space(_headforge("show", model, "-o", out, "--size", "256", "--backend", "numpy"), out)
    assert not out.exists() and _hidden(mnt) == []


def _stream(path: Path, n: int) -> Path:
    s = FAPStream.empty(n, fps=25, name="jaw")
    s.values[:, 2] = 512 + 512 * np.sin(np.linspace(0, 8, n))
    fap.write(s, path)
    return path


@pytest.mark.parametrize("target", ["out.mp4", "frames"])
def test_animate_on_a_full_disk(tmp_path, full_disk, target):
    mnt, leave = full_disk
    model = tiny_model(tmp_path / "model")
    leave(2048)
    out = mnt / target
    p = _headforge("animate", model, "--fap", _stream(tmp_path / "jaw.fap", 60), "-o", out, "--size", "128",
                   "--backend", "numpy")
    _one_line_no_space(p, out)
    assert not out.exists() and _hidden(mnt) == []


@pytest.mark.slow
def test_build_on_a_full_disk_keeps_the_previous_model(full_disk):
    """The sweep's case: the fit runs (a minute), then writing the model folder runs out of
    space.  The previous model stays, whole; nothing hidden is left."""
    if not (EXAMPLE / "subject.toml").is_file():
        pytest.skip("data/examples/example missing (make example-subject)")
    mnt, leave = full_disk
    out = mnt / "model"
    out.mkdir()
    (out / "metrics.json").write_text('{"subject": "example"}\n')
    (out / "example.wrl").write_text("the previous model\n")
    leave(200_000)                                  # a model folder takes ~10 MB
    p = _headforge("build", EXAMPLE, "-o", out, "--backend", "numpy", timeout=900)
    _one_line_no_space(p, out)
    assert (out / "example.wrl").read_text() == "the previous model\n"
    assert sorted(x.name for x in out.iterdir()) == ["example.wrl", "metrics.json"]
    assert _hidden(mnt) == []
