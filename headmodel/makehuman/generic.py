"""The generic head as the synthetic-subject generator sees it.

A :class:`Generic` bundles the generic head scene with the tables that tie it to MakeHuman
(``makehuman_index``: for every vertex of every mesh its base.obj vertex, -1 where none;
``makehuman_to_model``: the (4, 4) matrix from base.obj decimetres to model millimetres),
its feature points, and which meshes are the eyeballs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from headmodel import generic as gh
from headmodel.makehuman.assets import assets_root
from headmodel.scenegraph import Transform

__all__ = ["Generic", "load_generic", "generic_from"]


@dataclass(frozen=True, eq=False)
class Generic:
    """scene: the generic Scene; makehuman_index {mesh: (V,) int64}; makehuman_to_model (4, 4);
    feature_points {label: FeaturePoint}; makehuman_root: the asset folder; face: the skin
    mesh; eye_meshes (left, right); eye_pivots {eye mesh: (Transform names centred on it)};
    base_dir: folder the scene's texture urls are relative to; regions {name: (V_face,) bool}"""

    scene: object
    makehuman_index: dict
    makehuman_to_model: np.ndarray
    feature_points: dict
    makehuman_root: Path
    face: str = "Face"
    eye_meshes: tuple = ()
    eye_pivots: dict = field(default_factory=dict)
    base_dir: Path | None = None
    regions: dict = field(default_factory=dict)


def _eyes(scene, face: str) -> tuple[tuple, dict]:
    """(left eye mesh, right eye mesh) and {eye mesh: its own Transforms (not the Face's)}."""

    cands = [n for n in scene.meshes() if "eye" in n.lower() and "lash" not in n.lower()
             and "brow" not in n.lower() and "lid" not in n.lower() and n != face]
    cents = {n: scene.world_points(n).mean(axis=0) for n in cands}
    left = sorted((n for n in cands if cents[n][0] > 0), key=lambda n: -len(scene.node(n).points))
    right = sorted((n for n in cands if cents[n][0] < 0), key=lambda n: -len(scene.node(n).points))
    eyes = tuple(x[0] for x in (left, right) if x)
    ancestors = {}
    for node, _, anc in scene.walk():
        g = getattr(node, "geometry", None)
        if g is not None and g.name:
            ancestors[g.name] = [a.name for a in anc if isinstance(a, Transform) and a.name]
    shared = set(ancestors.get(face, ()))
    pivots = {e: tuple(a for a in ancestors.get(e, ()) if a not in shared) for e in eyes}
    return eyes, {e: p for e, p in pivots.items() if p}


def generic_from(scene, makehuman_index: dict, makehuman_to_model, feature_points: dict,
                 makehuman_root=None, face: str = "Face", base_dir=None, regions: dict | None = None) -> Generic:
    """A Generic from its parts (the tables are checked against the scene's meshes)."""

    meshes = scene.meshes()
    if face not in meshes:
        raise ValueError(f"the generic head has no mesh {face!r}")
    idx = {}
    for name, ifs in meshes.items():
        a = np.asarray(makehuman_index.get(name, np.full(ifs.n_points, -1)), dtype=np.int64)
        if a.shape != (ifs.n_points,):
            raise ValueError(f"makehuman_index[{name!r}] has shape {a.shape}, the mesh {ifs.n_points} points")
        idx[name] = a
    eyes, pivots = _eyes(scene, face)
    return Generic(scene, idx, np.asarray(makehuman_to_model, dtype=np.float64), dict(feature_points),
                   assets_root(makehuman_root), face, eyes, pivots, Path(base_dir) if base_dir else None,
                   dict(regions or {}))


@lru_cache(maxsize=2)
def _load(makehuman_root) -> Generic:
    scene, fps = gh.load_generic_head()
    regions = gh.generic_regions()
    masks = {k: np.asarray(v) for k, v in regions.items() if isinstance(v, np.ndarray) and v.dtype == bool}
    return generic_from(scene, regions["makehuman_index"], regions["makehuman_to_model"], fps, makehuman_root,
                        base_dir=gh.generic_dir(), regions=masks)


def load_generic(makehuman_root=None) -> Generic:
    """The project's generic head (headmodel.generic: headmodel/data/generic_head, or the folder
    ``HEADFORGE_GENERIC_DIR`` names) as a Generic (cached; do not mutate)."""
    return _load(None if makehuman_root is None else str(makehuman_root))
