"""Kernels are built once; a SIGTERM or SIGINT that comes while one is built arrives after it;
a read-only install with no cache folder still draws."""

import os
import shutil
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

from headmodel._jit import build_once


def test_built_once_across_threads():
    calls = []

    def build():
        calls.append(1)
        return lambda x: x + 1

    results = []
    threads = [threading.Thread(target=lambda: results.append(build_once("test-once", build)(1))) for _ in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results == [2] * 8 and calls == [1]


def test_a_signal_during_the_build_arrives_after_it():
    code = textwrap.dedent("""
        import os, signal, time
        from headmodel._jit import build_once
        log = []
        def handler(signum, frame):
            log.append("signal")
            raise SystemExit(143)
        signal.signal(signal.SIGTERM, handler)
        def build():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)                    # a handler would run here, inside the build
            log.append("built")
            return len
        try:
            build_once("slow", build)
        finally:
            print(",".join(log), flush=True)
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 143, p.stderr
    assert p.stdout.strip() == "built,signal"


_DRAW = """
import ctypes, os
if os.geteuid() == 0:          # root writes anywhere: drop what bypasses permission bits
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2, 3):      # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER
        assert libc.prctl(24, cap, 0, 0, 0) == 0
    os.execv(sys.executable, [sys.executable, "-c", CHILD])
"""

_CHILD = """
import numpy as np
import headmodel
from headmodel.generic import generic_dir, load_generic_head
from headmodel.render import render_scene
assert headmodel.__file__.startswith(os.environ["COPY"]), headmodel.__file__
scene, _ = load_generic_head()
img = render_scene(scene, "front", (64, 64), backend="numpy", base_dir=generic_dir())
print(int((img.min(axis=2) < 200).sum()))
"""


def _draw_from(copy: Path, home: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(copy), "HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache"),
           "COPY": str(copy)}
    env.pop("NUMBA_CACHE_DIR", None)
    code = "import os, sys\nCHILD = " + repr("import os\n" + _CHILD) + "\n" + _DRAW + _CHILD
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                          cwd=tmp_path)


def test_kernels_cache_in_the_users_folder_never_in_a_read_only_install(tmp_path):
    """An installed package is not written into: the compiled kernels are cached in the user's
    cache folder, and where none is writable they are compiled for the process only (numba
    itself refuses to make a cached kernel then) and a picture is still drawn."""
    import headmodel

    copy = tmp_path / "site"
    shutil.copytree(Path(headmodel.__file__).parent, copy / "headmodel",
                    ignore=shutil.ignore_patterns("__pycache__"))
    locked, home = tmp_path / "locked-home", tmp_path / "home"
    locked.mkdir()
    home.mkdir()
    frozen = [copy, locked, *copy.rglob("*")]
    for p in frozen:
        p.chmod(0o555 if p.is_dir() else 0o444)
    try:
        no_cache = _draw_from(copy, locked, tmp_path)
        cached = _draw_from(copy, home, tmp_path)
    finally:
        for q in frozen:
            q.chmod(0o755 if q.is_dir() else 0o644)
    for p in (no_cache, cached):
        assert p.returncode == 0, p.stderr[-2000:]
        assert int(p.stdout.split()[-1]) > 500                   # the head is drawn
    assert not list(copy.rglob("*.nbi"))                         # the install is never written
    assert list((home / ".cache" / "headforge" / "numba").rglob("*.nbi"))
