"""A stop signal whose exception Python swallows still stops the run before it commits.

CI once saw SIGTERM land inside ``logging``'s fork callback while ``headforge animate``
started a subprocess: the interpreter printed "Exception ignored", the frame loop went on
and the video was renamed into place with exit status 0.  These tests swallow the
exception on purpose (a ``__del__`` that signals its own process) and check that nothing
is committed and the status is the signal's.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import pytest

from headmodel.atomic import atomic_dir, atomic_write_text
from headmodel.stop_request import (Terminated, clear_stop_request, raise_if_stop_requested,
                                    request_stop, stop_requested)


@pytest.fixture(autouse=True)
def _no_request_left():
    clear_stop_request()
    yield
    clear_stop_request()


def test_a_stop_request_refuses_the_commit_of_a_file(tmp_path):
    out = tmp_path / "posed.wrl"
    out.write_text("previous\n")
    request_stop(signal.SIGTERM)
    with pytest.raises(Terminated):
        atomic_write_text(out, "new\n")
    assert out.read_text() == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["posed.wrl"]


def test_a_stop_request_refuses_the_swap_of_a_folder(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (out / "metrics.json").write_text("{}\n")
    request_stop(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with atomic_dir(out) as tmp:
            (tmp / "metrics.json").write_text('{"new": 1}\n')
    assert (out / "metrics.json").read_text() == "{}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]


def test_the_first_request_wins_and_is_raised_until_cleared():
    assert stop_requested() is None
    raise_if_stop_requested()                                   # nothing asked: no-op
    request_stop(signal.SIGTERM)
    request_stop(signal.SIGINT)
    assert stop_requested() == signal.SIGTERM
    for _ in range(2):
        with pytest.raises(Terminated, match="SIGTERM"):
            raise_if_stop_requested()


_SWALLOWED = """
    import os, signal, sys, time, weakref
    from pipeline.failure_lines import install_signal_handlers
    from headmodel.atomic import atomic_write_text

    class Thing:
        pass

    def signal_in_callback(_):                  # an exception here is only printed
        os.kill(os.getpid(), signal.{sig})
        for _ in range(1000):                   # let the handler run here
            pass

    install_signal_handlers()
    thing = Thing()
    ref = weakref.ref(thing, signal_in_callback)
    del thing
    print("went on", flush=True)
    atomic_write_text({out!r}, "new\\n")
"""

_IN_FINALISER = """
    import os, signal, time
    from pipeline.failure_lines import install_signal_handlers

    class SignalsOnCollection:
        def __del__(self):
            os.kill(os.getpid(), signal.{sig})
            for _ in range(1000):
                pass

    install_signal_handlers()
    SignalsOnCollection()
    time.sleep(2)
    print("went on", flush=True)
"""


def _run(code: str, **fields) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code.format(**fields))],
                          capture_output=True, text=True, timeout=60,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


@pytest.mark.parametrize("sig, exc", [("SIGTERM", "Terminated"), ("SIGINT", "KeyboardInterrupt")])
def test_a_swallowed_signal_still_stops_the_commit(tmp_path, sig, exc):
    out = tmp_path / "posed.wrl"
    out.write_text("previous\n")
    r = _run(_SWALLOWED, sig=sig, out=str(out))
    assert "Exception ignored" in r.stderr and "went on" in r.stdout, r.stderr   # it was swallowed
    assert r.returncode != 0 and exc in r.stderr.splitlines()[-1], r.stderr
    assert out.read_text() == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["posed.wrl"]


@pytest.mark.parametrize("sig, exc", [("SIGTERM", "Terminated"), ("SIGINT", "KeyboardInterrupt")])
def test_a_signal_in_a_finaliser_is_raised_a_moment_later(sig, exc):
    r = _run(_IN_FINALISER, sig=sig)
    assert "Exception ignored" not in r.stderr, r.stderr
    assert "went on" not in r.stdout and r.returncode != 0, r.stderr
    assert exc in r.stderr.splitlines()[-1] and "_retry_stop" in r.stderr, r.stderr   # the retry raised it


_IN_A_LIBRARY = """
    import os, signal, sys, time
    sys.path.insert(0, {folder!r})
    from pipeline.failure_lines import install_signal_handlers
    import thirdparty

    install_signal_handlers()
    thirdparty.busy({seconds})
    print("back in our code", flush=True)
    t = time.monotonic()
    while time.monotonic() - t < 5:
        pass
"""

_LIBRARY = """
import os, signal, time

def busy(seconds):
    os.kill(os.getpid(), signal.SIGTERM)
    t = time.monotonic()
    while time.monotonic() - t < seconds:   # its own Python code, perhaps a callback from C
        pass
    print("library finished", flush=True)
"""


def test_a_signal_in_another_library_is_raised_back_in_our_code(tmp_path):
    (tmp_path / "thirdparty.py").write_text(_LIBRARY)
    r = _run(_IN_A_LIBRARY, folder=str(tmp_path), seconds=0.3)
    assert "library finished" in r.stdout and "back in our code" in r.stdout, r.stderr
    assert r.returncode != 0 and "Terminated" in r.stderr.splitlines()[-1]
    assert "thirdparty.py" not in r.stderr.split("_retry_stop")[0], r.stderr    # not raised in it


def test_a_library_that_does_not_return_is_stopped_after_a_second(tmp_path):
    (tmp_path / "thirdparty.py").write_text(_LIBRARY)
    t = time.monotonic()
    r = _run(_IN_A_LIBRARY, folder=str(tmp_path), seconds=30)
    assert time.monotonic() - t < 15 and r.returncode != 0, r.stderr
    assert "library finished" not in r.stdout and "Terminated" in r.stderr.splitlines()[-1]
