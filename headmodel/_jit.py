"""Each numba kernel built once per process: safe from threads, and from signals.

numba compiles a kernel (or loads it from its cache) through llvmlite's ctypes callbacks.
A SIGTERM or SIGINT handler that raises (``pipeline.failure_lines``) while the main thread
is inside such a callback has its exception printed as "ignored" and dropped, and the
stopped command runs on to the end (seen in ``tests/reliability/test_temporaries.py``).
While a kernel is built in the calling thread, the two signals are held back; they arrive
as soon as it is built.

Compiled code is cached between processes in the user's cache folder (platformdirs:
``~/.cache/headforge/numba`` on Linux; ``NUMBA_CACHE_DIR`` wins), not next to the modules:
an installed package is not written into.  Where no cache folder is writable (a home that is
not one's own) numba refuses to make a cached kernel at all, so :func:`njit` then compiles it
for this process only.
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Callable

import platformdirs

__all__ = ["build_once", "njit"]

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


def njit(signature, **options):
    """``numba.njit(signature, cache=True, nogil=True, **options)``, uncached where no cache
    folder can be written.  Called inside a kernel's build: numba is imported there."""
    import numba

    if not numba.config.CACHE_DIR:
        numba.config.CACHE_DIR = str(Path(platformdirs.user_cache_dir("headforge")) / "numba")

    def decorate(fn):
        try:
            return numba.njit(signature, cache=True, nogil=True, **options)(fn)
        except RuntimeError as e:
            if "no locator available" not in str(e):
                raise
            return numba.njit(signature, cache=False, nogil=True, **options)(fn)
    return decorate
