"""Subject files stay inside the subject folder.

A manifest names its files relative to its own folder.  A path that leaves it
(``scan = "../../outside/neutral.ply"``, an absolute path elsewhere, or a symlink inside the
folder pointing out of it) would make a subject directory that cannot be copied, archived
or handed to a Dask worker on another machine as one folder, and lets a manifest read any
file its user can: each such path is refused, naming the key.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["resolved_inside", "outside_reason"]


def resolved_inside(path: Path, root: Path) -> tuple[Path, bool]:
    """(``path`` with every symlink followed, whether it lies inside ``root`` resolved)."""
    real = Path(path).resolve()
    base = Path(root).resolve()
    return real, real == base or base in real.parents


def outside_reason(path: Path, root: Path) -> str | None:
    """Why ``path`` is not a file of the subject folder ``root``, or None when it is."""
    real, inside = resolved_inside(path, root)
    if inside:
        return None
    lexical = Path(os.path.normpath(Path(path).absolute()))
    via = " through a symlink" if lexical == Path(root) or Path(root) in lexical.parents else ""
    return (f"leaves the subject folder {Path(root).resolve()}{via} (resolves to {real}); "
            "subject files must lie inside it")
