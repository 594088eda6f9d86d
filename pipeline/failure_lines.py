"""The one line a command ends in when the machine, not the input, fails, and the signals
that stop a command cleanly.

An :class:`OSError` (no space left, permission denied, a read-only folder, too many open
files) is bad input of the environment: one line naming the path and the cause, exit
status 2, like :class:`headmodel.errors.InputError`.  The writers are atomic
(:mod:`headmodel.atomic`), so by the time the error reaches the command line the
temporaries are gone and the previous output is in place.

SIGTERM (``kill``, a batch system's time limit) and SIGINT (Ctrl-C) become exceptions in
the main thread, so every ``with atomic_...`` block on the way out removes its temporary
before the process ends with the signal's usual status (143, 130).  Where Python would
print and drop that exception (a finaliser, a fork callback) it is raised a moment later
instead, and :mod:`headmodel.stop_request` keeps any output from being committed after it.
"""

from __future__ import annotations

import errno
import os
import signal

from headmodel.stop_request import Terminated, raise_if_stop_requested, request_stop, stop_raised, stop_requested
__all__ = ["Terminated", "os_error_line", "os_error_hint", "install_signal_handlers", "cancel_retry",
           "stop_retrying", "signal_exit_status"]


_HINTS = {
    errno.ENOSPC: "free some space or write elsewhere (-o)",
    errno.EDQUOT: "free some space or write elsewhere (-o)",
    errno.EROFS: "write elsewhere (-o)",
    errno.EACCES: "check the permissions or write elsewhere (-o)",
    errno.EPERM: "check the permissions or write elsewhere (-o)",
    errno.EMFILE: "raise the limit (ulimit -n) or run fewer workers",
    errno.ENFILE: "raise the limit (ulimit -n) or run fewer workers",
}


def os_error_hint(e: OSError) -> str | None:
    """What the user can do about ``e`` (a full disk, permissions, a read-only folder, too
    many open files), or None."""
    return _HINTS.get(e.errno)


def os_error_line(e: OSError) -> str:
    """``<path>: <cause> (<what to do>)`` for an OSError; the second path of a rename too."""
    cause = e.strerror or (os.strerror(e.errno) if e.errno else None) or str(e) or type(e).__name__
    hint = os_error_hint(e)
    tail = f" ({hint})" if hint else ""
    if e.filename is None:
        return f"{cause}{tail}"
    where = os.fsdecode(e.filename)
    if e.filename2 is not None:
        where += f" -> {os.fsdecode(e.filename2)}"
    return f"{where}: {cause}{tail}"


# Python prints and drops an exception raised in these (a finaliser; the os.fork callbacks
# logging registers, which run when imageio-ffmpeg starts ffmpeg with a preexec_fn)
_SWALLOWING = frozenset({"__del__", "_acquireLock", "_releaseLock", "_after_at_fork_child_reinit_locks"})
# the packages whose code is written to be stopped anywhere (``with atomic_...`` blocks)
_OURS = frozenset({"headmodel", "fitting", "adt_synthesis", "subject", "synth", "pipeline", "__main__"})
# compilers an exception leaves broken: a stop raised while numba compiles a kernel made the
# next call fail ("no compiled object yet") and llvmlite's finalisers raise at exit; a stop
# waits for them however long they take (seconds)
_UNINTERRUPTIBLE = frozenset({"numba", "llvmlite"})
_RETRY_S = 0.05
# how long a stop waits for the program to come back to our code before it is raised
# wherever it is (a library blocked waiting must not keep a Ctrl-C from working)
_PATIENCE_S = 1.0
_waited = 0.0


def _swallows(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_name in _SWALLOWING:
            return True
        frame = frame.f_back
    return False


def _compiling(frame) -> bool:
    while frame is not None:
        if str(frame.f_globals.get("__name__", "")).split(".")[0] in _UNINTERRUPTIBLE:
            return True
        frame = frame.f_back
    return False


def _ours(frame) -> bool:
    """Whether the interrupted code is the product's own: another library's Python code may
    be a callback from C (llvmlite's object cache while numba compiles: raising there was
    dropped and the process then crashed with SIGSEGV, seen in CI)."""
    return frame is not None and str(frame.f_globals.get("__name__", "")).split(".")[0] in _OURS


def _stop(signum, frame) -> None:
    """Remember the stop, then raise it here when the product's own code was interrupted,
    else a moment later (SIGALRM): where raising would only be printed and dropped, or would
    break a compiler, it waits as long as it takes, in another library's code up to
    _PATIENCE_S."""
    global _waited
    request_stop(signum)
    if _swallows(frame) or _compiling(frame) or (not _ours(frame) and _waited < _PATIENCE_S):
        _waited += _RETRY_S
        signal.setitimer(signal.ITIMER_REAL, _RETRY_S)
        return
    cancel_retry()
    raise_if_stop_requested()


def _retry_stop(signum, frame) -> None:
    # nothing once the stop's exception is on its way out (a second one would land in the
    # clean-up it runs)
    if stop_requested() is not None and not stop_raised():
        _stop(stop_requested(), frame)


def cancel_retry() -> None:
    """Cancel a pending retry of the stop (a later stop gets its full patience again)."""
    global _waited
    signal.setitimer(signal.ITIMER_REAL, 0)
    _waited = 0.0


def stop_retrying() -> None:
    """Cancel a pending retry and ignore any still to come (the command line on its way out:
    at the interpreter's shutdown SIGALRM's default action would end the process)."""
    cancel_retry()
    signal.signal(signal.SIGALRM, signal.SIG_IGN)


def install_signal_handlers() -> None:
    """SIGTERM raises :class:`Terminated` and SIGINT KeyboardInterrupt in the main thread,
    both remembered first so no atomic write commits after them (SIGINT is left ignored
    when a parent set it so)."""
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGALRM, _retry_stop)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _stop)


def signal_exit_status(signum: int) -> int:
    """The shell's status for a process ended by ``signum`` (128 + number)."""
    return 128 + int(signum)
