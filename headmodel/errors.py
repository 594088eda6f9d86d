"""The one exception type for bad user input.

Raised with a message that names the file, the place in it and what was expected; the
command line prints the message alone (no traceback) and exits with status 2.
"""

from __future__ import annotations

__all__ = ["InputError"]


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
