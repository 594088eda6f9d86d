"""Temporary names that say who owns them, and the sweep of the ones whose owner is gone.

Every temporary file or folder HeadForge writes beside an output is named
``.<output name>.<host>-<pid>.<random>``: a run killed with ``kill -9`` (or by a power cut)
cannot remove its own, so the next run writing the same output removes those whose
process no longer exists on this host.  A temporary of another host (an output folder on a
network share written by Dask workers elsewhere) or of a process still alive is never
touched; nor is anything not named this way.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
from pathlib import Path

__all__ = ["temp_prefix", "old_prefix", "owner_of", "process_alive", "remove_stale"]

# host names may hold dots and dashes; the tag keeps letters, digits and '-' only, so the
# fields of the name stay separable by '.'
_HOST = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())[:40] or "host"
_TAG = re.compile(r"^(?P<host>[A-Za-z0-9-]+)-(?P<pid>[0-9]+)\.")


def temp_prefix(path: str | Path) -> str:
    """The prefix of this process's temporaries for output ``path`` (``mkstemp``/``mkdtemp``
    add the random part): ``.<name>.<host>-<pid>.``."""
    return f".{Path(path).name}.{_HOST}-{os.getpid()}."


def old_prefix(path: str | Path) -> str:
    """The prefix of the previous folder ``path`` while a new one is swapped in for it."""
    return f".{Path(path).name}.old.{_HOST}-{os.getpid()}."


def owner_of(entry_name: str, output_name: str) -> tuple[str, int, bool] | None:
    """(host, pid, is the previous output kept aside) of the temporary ``entry_name`` of
    output ``output_name``, or None when the name is not one of HeadForge's owned
    temporaries for it."""
    head = f".{output_name}."
    if not entry_name.startswith(head):
        return None
    rest = entry_name[len(head):]
    old = rest.startswith("old.")
    m = _TAG.match(rest[4:] if old else rest)
    return (m.group("host"), int(m.group("pid")), old) if m else None


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (a process of another user counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(path: str | Path) -> list[Path]:
    """Remove the temporaries beside output ``path`` left by dead processes of this host;
    returns what was removed.  A previous output kept aside by a swap that was killed before
    the new one was renamed in is put back instead when ``path`` is missing (it is the last
    good model).  Errors while removing are ignored: a leftover that cannot be removed must
    not stop the run that found it."""
    path = Path(path)
    removed = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for e in entries:
        owner = owner_of(e.name, path.name)
        if owner is None or owner[0] != _HOST or owner[1] == os.getpid() or process_alive(owner[1]):
            continue
        p = Path(e.path)
        try:
            if owner[2] and not os.path.lexists(path):
                os.replace(p, path)
                continue
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(p)
            else:
                p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed
