"""Kernels are built once, and a SIGTERM or SIGINT that comes while one is built arrives after it."""

import subprocess
import sys
import textwrap
import threading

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
