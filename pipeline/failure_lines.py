"""The one line a command ends in when the machine, not the input, fails, and the signals
that stop a command cleanly.

An :class:`OSError` (no space left, permission denied, a read-only folder, too many open
files) is bad input of the environment: one line naming the path and the cause, exit
status 2, like :class:`headmodel.errors.InputError`.  The writers are atomic
(:mod:`headmodel.atomic`), so by the time the error reaches the command line the
temporaries are gone and the previous output is in place.

SIGTERM (``kill``, a batch system's time limit) and SIGINT (Ctrl-C) become exceptions in
the main thread, so every ``with atomic_...`` block on the way out removes its temporary
before the process ends with the signal's usual status (143, 130).
"""

from __future__ import annotations

import errno
import os
import signal

__all__ = ["Terminated", "os_error_line", "os_error_hint", "install_signal_handlers", "signal_exit_status"]


class Terminated(BaseException):
    """SIGTERM arrived.  A BaseException like KeyboardInterrupt, so ``except Exception``
    in a worker loop does not swallow it."""

    def __init__(self, signum: int):
        super().__init__(f"terminated by {signal.Signals(signum).name}")
        self.signum = signum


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


def _raise_terminated(signum, frame) -> None:
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """SIGTERM raises :class:`Terminated` and SIGINT KeyboardInterrupt in the main thread
    (SIGINT's handler is Python's default unless a parent set it to ignore; it is put back)."""
    signal.signal(signal.SIGTERM, _raise_terminated)
    if signal.getsignal(signal.SIGINT) in (signal.SIG_DFL, None):
        signal.signal(signal.SIGINT, signal.default_int_handler)


def signal_exit_status(signum: int) -> int:
    """The shell's status for a process ended by ``signum`` (128 + number)."""
    return 128 + int(signum)
