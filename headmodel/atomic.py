"""Atomic file output: write to a temporary name in the same folder, then rename.

An interrupted run therefore leaves either the previous file or the new one, never half.
Temporaries carry their process id (:mod:`headmodel.temp_names`); the next write of the
same output removes those a killed run left.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from headmodel.stop_request import raise_if_stop_requested
from headmodel.temp_names import old_prefix, remove_stale, temp_prefix

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_path", "atomic_dir", "swap_in_dir",
           "named_os_error"]


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    ``suffix`` defaults to the target's own suffix, so libraries that pick a format from
    the file name (imageio, open3d) still see the right one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(path)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path), suffix=suffix if suffix is not None else path.suffix,
                               dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600); outputs get the usual umask-based mode
        umask = os.umask(0)
        os.umask(umask)
        if tmp_path.exists():
            os.chmod(tmp_path, 0o666 & ~umask)
        raise_if_stop_requested()               # a stop whose exception Python swallowed
        os.replace(tmp_path, path)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        if isinstance(e, OSError):
            raise named_os_error(e, tmp_path, path) from e
        raise


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a fresh temporary folder next to ``path``; on success it replaces ``path``.

    An existing ``path`` is moved aside first and removed only after the new folder is in
    place, so an interrupted or failed run leaves the last good folder untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(path)
    tmp = Path(tempfile.mkdtemp(prefix=temp_prefix(path), dir=path.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)
    try:
        yield tmp
        swap_in_dir(tmp, path)
    except BaseException as e:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(e, OSError):
            raise named_os_error(e, tmp, path) from e
        raise


def named_os_error(e: OSError, tmp: Path, path: Path) -> OSError:
    """``e`` naming the output the user asked for instead of a temporary name that no longer
    exists (``tmp`` itself or a file inside it), or naming ``path`` when ``e`` names nothing
    (a library's write that failed with "No space left on device")."""
    name = e.filename
    if name is not None:
        try:
            rel = Path(os.fsdecode(name)).relative_to(tmp)
        except ValueError:
            return e
        name = path / rel if str(rel) != "." else path
    else:
        name = path
    return OSError(e.errno, e.strerror or str(e), str(name))      # OSError picks the errno's subclass


def swap_in_dir(new: Path, path: Path) -> None:
    """Rename folder ``new`` onto ``path``, keeping the old one until the new one is in place."""
    raise_if_stop_requested()                   # a stop whose exception Python swallowed
    if not path.exists():
        os.replace(new, path)
        return
    old = Path(tempfile.mkdtemp(prefix=old_prefix(path), dir=path.parent))
    os.rmdir(old)
    os.replace(path, old)
    try:
        os.replace(new, path)
    except BaseException:
        os.replace(old, path)
        raise
    shutil.rmtree(old, ignore_errors=True)
