"""The one exception type for bad user input.

Raised with a message that names the file, the place in it and what was expected; the
command line prints the message alone (no traceback) and exits with status 2.
"""

from __future__ import annotations

import contextlib

__all__ = ["InputError", "about"]


class InputError(ValueError):
    """Bad input: a file, a value or an option the program cannot use."""

    def __init__(self, message: str, *, path=None, line: int | None = None, column: int | None = None):
        where = ""
        if path is not None:
            where = str(path)
            if line is not None:
                where += f":{line}"
                if column is not None:
                    where += f":{column}"
            where += ": "
        super().__init__(where + message)
        self.path = path
        self.line = line
        self.column = column


@contextlib.contextmanager
def about(path):
    """An InputError raised inside that names no file is given ``path`` (a fit's "the scan
    covers only 12 % of the face" is about the scan the caller read)."""
    try:
        yield
    except InputError as e:
        if e.path is not None:
            raise
        raise InputError(str(e), path=path, line=e.line, column=e.column) from None
