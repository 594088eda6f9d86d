"""The project's generic head (package data ``headmodel/data/generic_head/``), built by
``make generic-head``.

Files: ``generic_head.wrl`` (the neutral scene graph), ``feature_points.json`` (MPEG-4
feature points as node + vertex or triangle + barycentric, plus free ``positions`` such as
7.1), ``regions.npz`` (vertex masks over the Face and the MakeHuman vertex map),
``generic_head.json`` (counts, FAPUs, provenance), ``skin.png``, ``iris.png``.
``HEADFORGE_GENERIC_DIR`` overrides the folder.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from headmodel.resources import generic_head_dir
from headmodel.feature_points import read_feature_points, read_fixed_positions
from headmodel.formats import vrml97

__all__ = ["GENERIC_DIR", "generic_dir", "load_generic_head", "generic_feature_points",
           "generic_fixed_positions", "generic_regions", "REGION_NAMES"]

GENERIC_DIR = generic_head_dir()
REGION_NAMES = ("face", "lips", "eyelids", "ears", "scalp", "neck", "nose", "rigid")


def generic_dir() -> Path:
    """The generic head's folder (HEADFORGE_GENERIC_DIR, read at import, else the package's)."""
    return GENERIC_DIR


@lru_cache(maxsize=1)
def _scene():
    return vrml97.read(GENERIC_DIR / "generic_head.wrl")


def generic_feature_points() -> dict:
    """{label: FeaturePoint} of the generic head (feature_points.json's ``points``)."""
    return dict(_points())


@lru_cache(maxsize=1)
def _points():
    return read_feature_points(GENERIC_DIR / "feature_points.json")


def generic_fixed_positions() -> dict[str, np.ndarray]:
    """{label: (3,) mm} feature points with no surface (7.1, the top of the spine)."""

    return read_fixed_positions(GENERIC_DIR / "feature_points.json")


def load_generic_head():
    """(Scene, {label: FeaturePoint}): a fresh copy of the generic head, safe to deform."""
    return _scene().copy(), generic_feature_points()


@lru_cache(maxsize=1)
def _regions() -> dict:
    with np.load(GENERIC_DIR / "regions.npz") as z:
        out = {k: z[k].astype(bool) for k in REGION_NAMES}
        out["makehuman_index"] = {k[len("makehuman_index_"):]: z[k].astype(np.int64)
                                  for k in z.files if k.startswith("makehuman_index_")}
        out["makehuman_to_model"] = z["makehuman_to_model"].astype(np.float64)
    for v in list(out.values()) + list(out["makehuman_index"].values()):
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    return out


def generic_regions() -> dict:
    """Vertex regions of the generic Face (cached, read-only arrays).

    face, lips, eyelids, ears, scalp, neck, nose, rigid : (V,) bool over Face vertices;
    makehuman_index : {mesh name: (n,) int64 base.obj vertex of each vertex, -1 where none};
    makehuman_to_model : (4, 4) float64, base.obj decimetres -> model mm, so a MakeHuman
    target row (i, d) moves model vertex j (makehuman_index[j] == i) by w * M[:3, :3] @ d.
    """
    return _regions()
