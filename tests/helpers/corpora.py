"""The optional development corpora from outside the project (real scans, ICT-FaceKit).

They are not part of the product and not in the repository: a clone has none of them, and
the tests that use them skip with the reason.  They are looked for in ``HEADFORGE_CORPORA``
if set, else in the ``data`` folder of a sibling folder ``shared`` beside the repository
(where the team's machines keep them).  This is the only place in the repository that names that folder.

    python tests/helpers/corpora.py     prints the folder looked in (for CI, which runs the
                                        suite in a clone with nothing beside it)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

__all__ = ["corpora_root", "corpus_file"]

_DEFAULT = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


def corpora_root() -> Path:
    """The folder holding ``real-scans/`` and ``ict-facekit/`` (it may not exist)."""
    env = os.environ.get("HEADFORGE_CORPORA")
    return Path(env) if env else _DEFAULT.resolve()


def corpus_file(*parts: str) -> Path:
    """The corpus file ``parts`` under :func:`corpora_root`, or skip the calling test saying
    which file is missing and where it was looked for."""
    path = corpora_root().joinpath(*parts)
    if not path.exists():
        pytest.skip(f"optional corpus file {'/'.join(parts)} not found under {corpora_root()} "
                    "(set HEADFORGE_CORPORA to the folder with real-scans/ and ict-facekit/)")
    return path


if __name__ == "__main__":
    sys.stdout.write(f"{corpora_root()}\n")
