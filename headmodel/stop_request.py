"""A stop signal (SIGTERM, SIGINT) remembered, so that no output is committed after it.

The signal handlers raise in the main thread, but Python can swallow that exception: a
handler that runs inside an ``os.fork`` callback (``logging``'s lock release when a
subprocess starts), a ``__del__`` or a weakref callback only prints "Exception ignored"
and carries on.  A run would then finish and rename its output into place as though no
one had asked it to stop.  Recording the request first lets :mod:`headmodel.atomic`
refuse to commit and the command line end with the signal's status anyway.
"""

from __future__ import annotations

import signal

__all__ = ["Terminated", "request_stop", "stop_requested", "stop_raised", "raise_if_stop_requested",
           "clear_stop_request"]


class Terminated(BaseException):
    """SIGTERM arrived.  A BaseException like KeyboardInterrupt, so ``except Exception``
    in a worker loop does not swallow it."""

    def __init__(self, signum: int):
        super().__init__(f"terminated by {signal.Signals(signum).name}")
        self.signum = signum


_requested: int | None = None
_raised = False


def request_stop(signum: int) -> None:
    """Remember that ``signum`` asked the process to stop (the first request wins)."""
    global _requested
    if _requested is None:
        _requested = int(signum)


def stop_requested() -> int | None:
    """The signal number of a stop request not yet acted on, or None."""
    return _requested


def stop_raised() -> bool:
    """Whether the stop request's exception has been raised (it is on its way out)."""
    return _raised


def clear_stop_request() -> None:
    """Forget a stop request (tests; a command line that handled it)."""
    global _requested, _raised
    _requested, _raised = None, False


def raise_if_stop_requested() -> None:
    """Raise the stop request's exception again (KeyboardInterrupt for SIGINT,
    :class:`Terminated` otherwise) if one was made."""
    global _raised
    if _requested is None:
        return
    _raised = True
    if _requested == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(_requested)
