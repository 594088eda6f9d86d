"""A Dask scheduler that cannot be used ends the batch in one line naming its address, within
the connect timeout, with nothing left behind (no output root)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from headmodel.resources import package_data_dir

EXAMPLES = package_data_dir("pipeline", "data", "examples")


def _batch(tmp_path: Path, address: str, *extra: str) -> tuple[subprocess.CompletedProcess, float, Path]:
    if not (EXAMPLES / "example" / "subject.toml").is_file():
        pytest.skip("data/examples/example missing (make example-subject)")
    out = tmp_path / "models"
    env = {**os.environ, "DASK_SCHEDULER_ADDRESS": address}
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "pipeline", "batch", str(EXAMPLES), "-o", str(out), *extra],
                       capture_output=True, text=True, env=env, timeout=120)
    return p, time.monotonic() - t0, out


def _one_line(p: subprocess.CompletedProcess) -> str:
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_refused_address_is_named_at_once(tmp_path):
    address = f"tcp://127.0.0.1:{_free_port()}"
    p, seconds, out = _batch(tmp_path, address)
    line = _one_line(p)
    assert line.startswith(f"headforge: error: cannot reach the Dask scheduler at {address}")
    assert "refused" in line
    assert seconds < 10, seconds
    assert not out.exists()


def test_silent_server_is_named_within_the_connect_timeout(tmp_path):
    """A port that accepts but never speaks (a firewall's tarpit, a hung scheduler)."""
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(8)                        # the kernel completes connections; nobody answers
        address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
        p, seconds, out = _batch(tmp_path, address, "--connect-timeout", "1")
    line = _one_line(p)
    assert f"Dask scheduler at {address} (no answer within 1 s)" in line
    assert seconds < 10, seconds
    assert not out.exists()


def test_a_server_that_is_not_dask_is_named(tmp_path):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    address = f"tcp://127.0.0.1:{srv.getsockname()[1]}"

    def garbage():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            c.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 64)
            c.close()

    threading.Thread(target=garbage, daemon=True).start()
    try:
        p, seconds, out = _batch(tmp_path, address, "--connect-timeout", "2")
    finally:
        srv.close()
    line = _one_line(p)
    assert address in line and "Dask scheduler" in line, line
    assert not out.exists()


def test_address_that_is_not_an_address(tmp_path):
    p, _, out = _batch(tmp_path, "bogus")
    assert "DASK_SCHEDULER_ADDRESS='bogus' is not a scheduler address" in _one_line(p)
    assert not out.exists()
