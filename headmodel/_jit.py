"""Each numba kernel built once per process: safe from threads, and from signals.

numba compiles a kernel (or loads it from its cache) through llvmlite's ctypes callbacks.
A SIGTERM or SIGINT handler that raises (``pipeline.failure_lines``) while the main thread
is inside such a callback has its exception printed as "ignored" and dropped, and the
stopped command runs on to the end (seen in ``tests/reliability/test_temporaries.py``).
While a kernel is built in the calling thread, the two signals are held back; they arrive
as soon as it is built.
"""

from __future__ import annotations

import signal
import threading
from typing import Callable

__all__ = ["build_once"]

_HELD = {signal.SIGINT, signal.SIGTERM}
_lock = threading.Lock()
_built: dict[str, Callable] = {}


def build_once(name: str, build: Callable[[], Callable]) -> Callable:
    """The kernel ``build()`` makes, built on the first call for ``name`` and kept."""
    kernel = _built.get(name)
    if kernel is None:
        with _lock:                         # frames are drawn on several threads
            kernel = _built.get(name)
            if kernel is None:
                old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
                try:
                    kernel = _built[name] = build()
                finally:
                    signal.pthread_sigmask(signal.SIG_SETMASK, old)
    return kernel
