"""Reading a whole input file, with the one error message every format gives."""

from __future__ import annotations

from pathlib import Path

from headmodel.errors import InputError

__all__ = ["read_bytes"]


def read_bytes(path: Path, what: str) -> bytes:
    """The bytes of ``path``; InputError naming the file if it cannot be read or is empty."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise InputError(f"cannot read the {what} file: {e.strerror or e}", path=path) from None
    if not data:
        raise InputError(f"empty {what} file", path=path)
    return data
