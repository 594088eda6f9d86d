"""Where the package's own data lives: the generic head, its ADT, the MakeHuman assets.

Everything the product reads at run time is package data under ``headmodel/data/`` and is
found through :mod:`importlib.resources`, so a wheel installed anywhere (read-only
included) finds it with no source tree beside it.  ``HEADFORGE_GENERIC_DIR`` and
``HEADFORGE_MAKEHUMAN`` point elsewhere, for a rebuilt generic head or other assets.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["package_data_dir", "generic_head_dir", "makehuman_dir"]


def package_data_dir(package: str, *parts: str) -> Path:
    """The folder ``parts`` inside ``package``'s data, as a real path.

    Raises RuntimeError when the package is not on a file system (a zip import), which no
    supported install produces: the readers need real files (open3d, pymeshlab, cv2)."""
    root = resources.files(package).joinpath(*parts)
    if not isinstance(root, Path):
        raise RuntimeError(f"{package} is not installed as files ({root!r}); install the wheel unpacked")
    return root


def generic_head_dir() -> Path:
    """The generic head's folder: ``HEADFORGE_GENERIC_DIR`` if set, else the package's own."""
    env = os.environ.get("HEADFORGE_GENERIC_DIR")
    return Path(env) if env else package_data_dir("headmodel", "data", "generic_head")


def makehuman_dir() -> Path:
    """The MakeHuman (CC0) asset folder: ``HEADFORGE_MAKEHUMAN`` if set, else the vendored copy."""
    env = os.environ.get("HEADFORGE_MAKEHUMAN")
    return Path(env) if env else package_data_dir("headmodel", "data", "makehuman")
