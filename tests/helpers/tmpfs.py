"""A small tmpfs mounted for one test (root only): the real file system faults the reliability
tests need (full, read-only)."""

from __future__ import annotations

import contextlib
import subprocess
import uuid
from pathlib import Path

import pytest


@contextlib.contextmanager
def mounted_tmpfs(parent: Path, size: str, why: str):
    """Yield a fresh tmpfs of ``size`` (e.g. '2m') mounted under ``parent``; pytest.skip naming
    ``why`` and the mount's complaint when it cannot be mounted (not root)."""
    mnt = parent / f"fs-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs {why} (needs root): {p.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)
