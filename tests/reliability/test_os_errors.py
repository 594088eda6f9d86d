"""The machine refuses (permission denied, a read-only folder, too many open files): one line
naming the path and the cause, exit 2, no traceback, the previous output intact, no
temporary left.  (A full disk: ``test_disk_full.py``.)

Root (CI) is not refused by permission bits, so the permission cases run the command with
the capabilities that bypass them (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER) dropped
from its bounding set: the kernel then checks root's files as it checks anyone's.  The
read-only folder is a real one: a tmpfs remounted read-only (root only; skipped, saying so,
otherwise).  Too many open files is real too: the child lowers its own RLIMIT_NOFILE and
holds every descriptor it may open before the command runs.
"""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.play_cases import tiny_model
from helpers.tmpfs import mounted_tmpfs
from headmodel.resources import package_data_dir

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")
_PR_CAPBSET_DROP = 24
_BYPASS_CAPS = (1, 2, 3)          # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER


def _drop_bypass_caps() -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in _BYPASS_CAPS:
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _headforge(*args, unprivileged=False, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=_drop_bypass_caps if unprivileged and os.geteuid() == 0 else None)


@pytest.fixture(scope="module")
def can_drop_caps():
    if os.geteuid() != 0:
        return
    p = subprocess.run([sys.executable, "-c", "pass"], preexec_fn=_drop_bypass_caps, capture_output=True)
    if p.returncode != 0:
        pytest.skip("running as root and cannot drop CAP_DAC_OVERRIDE (no CAP_SETPCAP here), "
                    "so permission bits would not refuse anything")


def _one_line(p: subprocess.CompletedProcess, pattern: str) -> str:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr, p.stderr
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("headforge: error")]
    assert len(errors) == 1, p.stderr
    assert re.match(pattern, errors[0]), errors[0]
    return errors[0]


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# -- permission denied ---------------------------------------------------------------------
def test_a_folder_without_write_permission_keeps_the_previous_file(tmp_path, can_drop_caps):
    model = tiny_model(tmp_path / "model")
    out_dir = tmp_path / "locked"
    out_dir.mkdir()
    out = out_dir / "posed.wrl"
    assert _headforge("pose", model, "--values", "open_jaw=100", "-o", out).returncode == 0
    before = out.read_bytes()
    out_dir.chmod(0o555)
    try:
        p = _headforge("pose", model, "--values", "open_jaw=900", "-o", out, unprivileged=True)
    finally:
        out_dir.chmod(0o755)
    _one_line(p, rf"headforge: error: {re.escape(str(out))}: cannot write here: folder "
                 rf"{re.escape(str(out_dir))} is not writable")
    assert out.read_bytes() == before and _names(out_dir) == ["posed.wrl"]


def test_an_unreadable_input_names_itself(tmp_path, can_drop_caps):
    model = tiny_model(tmp_path / "model")
    wrl = next(model.glob("*.wrl"))
    wrl.chmod(0o000)
    try:
        p = _headforge("pose", model, "--values", "open_jaw=900", "-o", tmp_path / "posed.wrl", unprivileged=True)
    finally:
        wrl.chmod(0o644)
    _one_line(p, rf"headforge: error: {re.escape(str(wrl))}: (cannot read the VRML file: )?Permission denied")
    assert not (tmp_path / "posed.wrl").exists()


# -- a read-only file system ---------------------------------------------------------------
@pytest.fixture
def read_only_fs(tmp_path):
    """(mount point, freeze()): a small tmpfs; ``freeze()`` remounts it read-only."""
    with mounted_tmpfs(tmp_path, "16m", "to make read-only") as mnt:
        yield mnt, lambda: subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True, capture_output=True)


def test_pose_and_show_into_a_read_only_folder(tmp_path, read_only_fs):
    mnt, freeze = read_only_fs
    model = tiny_model(tmp_path / "model")
    out = mnt / "posed.wrl"
    assert _headforge("pose", model, "--values", "open_jaw=100", "-o", out).returncode == 0
    before = out.read_bytes()
    freeze()
    for p, target in ((_headforge("pose", model, "--values", "open_jaw=900", "-o", out), out),
                      (_headforge("show", model, "-o", mnt / "head.png", "--backend", "numpy"), mnt / "head.png")):
        _one_line(p, rf"headforge: error: {re.escape(str(target))}: (cannot write here: folder "
                     rf"{re.escape(str(mnt))} is not writable|Read-only file system)")
    assert out.read_bytes() == before and _names(mnt) == ["posed.wrl"]


def test_build_into_a_read_only_model_folder_refuses_before_fitting(read_only_fs):
    """The check comes before the minute of fitting, and the previous model stays whole."""
    mnt, freeze = read_only_fs
    out = mnt / "model"
    out.mkdir()
    (out / "metrics.json").write_text('{"subject": "example"}\n')
    (out / "example.wrl").write_text("the previous model\n")
    freeze()
    p = _headforge("build", EXAMPLE, "-o", out, "--backend", "numpy", timeout=120)
    _one_line(p, rf"headforge: error: {re.escape(str(out))}.*(not writable|Read-only file system)")
    assert (out / "example.wrl").read_text() == "the previous model\n"
    assert _names(out) == ["example.wrl", "metrics.json"] and _names(mnt) == ["model"]


# -- too many open files -------------------------------------------------------------------
_HOLD_ALL_FILES = """
import os, resource, sys
from pipeline.cli import main
cut = sys.argv.index("--then")
first, second = sys.argv[1:cut], sys.argv[cut + 1:]
def run(argv):
    sys.argv = ["headforge", *argv]
    try:
        main()
    except SystemExit as e:
        return e.code or 0
    return 0
assert run(first) == 0                  # loads every module the command imports on the way
resource.setrlimit(resource.RLIMIT_NOFILE, (256, 256))
held = []
while True:
    try:
        held.append(os.open(os.devnull, os.O_RDONLY))
    except OSError:
        break
sys.exit(run(second))
"""


def test_too_many_open_files_is_one_line_and_keeps_the_previous_file(tmp_path):
    model = tiny_model(tmp_path / "model")
    out = tmp_path / "out" / "posed.wrl"
    out.parent.mkdir()
    assert _headforge("pose", model, "--values", "open_jaw=100", "-o", out).returncode == 0
    before = out.read_bytes()
    warm = ["pose", str(model), "--values", "open_jaw=300", "-o", str(tmp_path / "warm.wrl")]
    again = ["pose", str(model), "--values", "open_jaw=900", "-o", str(out)]
    p = subprocess.run([sys.executable, "-c", _HOLD_ALL_FILES, *warm, "--then", *again], capture_output=True, text=True,
                       timeout=300)
    # the output's folder, found unable to take a file before anything is computed
    _one_line(p, rf"headforge: error: {re.escape(str(out))}: cannot write here: folder {re.escape(str(out.parent))} "
                 r"refuses new files \(Too many open files; raise the limit \(ulimit -n\)")
    assert out.read_bytes() == before and _names(out.parent) == ["posed.wrl"]
