"""MPEG-4 feature points (FDP) and the FAPU distances measured between them.

A model's feature points live in ``feature_points.json`` beside its VRML file:
``{"points": {"3.5": {"node": "LeftEye", "vertex": 12}, "2.1": {"node": "Face",
"triangle": 40, "bary": [0.2, 0.3, 0.5]}, ...}}``.  Positions are evaluated in world
coordinates through the scene graph, so a feature point follows its node.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text

__all__ = ["FeaturePointSpec", "fdp_table", "FeaturePoint", "read_feature_points",
           "write_feature_points", "feature_point_positions", "fapu_from_points",
           "scene_fapu", "FAPU_POINTS", "read_fixed_positions"]


@dataclass(frozen=True)
class FeaturePointSpec:
    label: str
    group: int
    description: str
    driven_by: tuple[int, ...]


@lru_cache(maxsize=1)
def fdp_table() -> dict[str, FeaturePointSpec]:
    """The 84 MPEG-4 feature points by label ("2.1" ... "11.6"), in ascending label order."""
    text = resources.files("headmodel").joinpath("data/fdp_points.csv").read_text()
    out = {}
    for r in csv.DictReader(text.splitlines()):
        faps = tuple(int(x) for x in r["driven_by_faps"].split()) if r["driven_by_faps"].strip() else ()
        out[r["fdp"]] = FeaturePointSpec(r["fdp"], int(r["group"]), r["description"], faps)
    return dict(sorted(out.items(), key=lambda kv: tuple(int(p) for p in kv[0].split("."))))


@dataclass(frozen=True)
class FeaturePoint:
    """Where a feature point sits: a vertex of a node, or a point inside one of its triangles."""

    node: str
    vertex: int | None = None
    triangle: int | None = None       # index into the node's triangles()
    bary: tuple[float, float, float] | None = None

    def to_json(self) -> dict:
        if self.vertex is not None:
            return {"node": self.node, "vertex": int(self.vertex)}
        return {"node": self.node, "triangle": int(self.triangle), "bary": [float(b) for b in self.bary]}


def read_feature_points(path: str | Path) -> dict[str, FeaturePoint]:
    """Read ``feature_points.json``; ValueError naming the file and the bad entry."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
        pts = data["points"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a feature-point file ({e})") from None
    known = fdp_table()
    out = {}
    for label, entry in pts.items():
        if label not in known:
            raise ValueError(f"{path}: unknown feature point {label!r}")
        try:
            if "vertex" in entry:
                out[label] = FeaturePoint(str(entry["node"]), vertex=int(entry["vertex"]))
            else:
                b = tuple(float(x) for x in entry["bary"])
                if len(b) != 3:
                    raise ValueError("bary needs 3 numbers")
                out[label] = FeaturePoint(str(entry["node"]), triangle=int(entry["triangle"]), bary=b)
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{path}: feature point {label}: expected node + vertex or triangle + bary ({e})") from None
    return out


def read_fixed_positions(path: str | Path) -> dict[str, np.ndarray]:
    """The free 3D feature points of ``feature_points.json``: its optional ``positions``
    section ``{label: [x, y, z]}`` (points with no surface, such as 7.1 inside the head);
    {label: (3,) float64}.  ValueError naming the file and the bad entry."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: not a feature-point file ({e})") from None
    out = {}
    known = fdp_table()
    for label, xyz in (data.get("positions") or {}).items():
        try:
            p = np.asarray(xyz, dtype=np.float64)
        except (TypeError, ValueError):
            p = np.zeros(0)
        if label not in known or p.shape != (3,) or not np.isfinite(p).all():
            raise ValueError(f"{path}: position {label!r}: expected a known label and [x, y, z]")
        out[label] = p
    return out


def write_feature_points(path: str | Path, points: dict[str, FeaturePoint], extra: dict | None = None) -> None:
    """Write ``feature_points.json`` atomically, labels in ascending order."""

    order = [k for k in fdp_table() if k in points]
    data = {"points": {k: points[k].to_json() for k in order}}
    if extra:
        data.update(extra)
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")


def feature_point_positions(scene, points: dict[str, FeaturePoint]) -> dict[str, np.ndarray]:
    """World positions (3,) of feature points on a :class:`~headmodel.scenegraph.Scene`."""
    cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    out = {}
    for label, fp in points.items():
        if fp.node not in cache:
            ifs = scene.node(fp.node)
            cache[fp.node] = (scene.world_points(fp.node), ifs.triangles() if fp.vertex is None else None)
        W, T = cache[fp.node]
        if fp.vertex is not None:
            out[label] = W[fp.vertex].copy()
        else:
            if T is None:
                T = scene.node(fp.node).triangles()
                cache[fp.node] = (W, T)
            out[label] = np.asarray(fp.bary) @ W[T[fp.triangle]]
    return out


# FAPU definitions, mpeg4-fba.md 1.1: (name, point a, point b, axis or None for distance)
FAPU_POINTS = {
    "IRISD0": (("3.1", "3.3"), ("3.2", "3.4")),
    "ES0": (("3.5", "3.6"),),
    "ENS0": (("3.5", "9.15"), ("3.6", "9.15")),
    "MNS0": (("9.15", "2.2"),),
    "MW0": (("8.3", "8.4"),),
}
_FAPU_AXIS = {"IRISD0": 1, "ES0": 0, "ENS0": 1, "MNS0": 1, "MW0": 0}


def fapu_from_points(positions: dict[str, np.ndarray]) -> dict[str, float]:
    """The five FAPU distances (model units, not /1024) from feature-point positions (3,).

    IRISD0, ENS0, MNS0 are vertical (y) separations, ES0 and MW0 horizontal (x), averaged
    over the left and right pairs where the definition has both.  For ENS0 the eye point is
    the pupil centre's height.  KeyError names a missing point.
    """
    out = {}
    for name, pairs in FAPU_POINTS.items():
        axis = _FAPU_AXIS[name]
        vals = []
        for a, b in pairs:
            if a not in positions or b not in positions:
                raise KeyError(f"FAPU {name} needs feature points {a} and {b}")
            vals.append(abs(float(positions[a][axis] - positions[b][axis])))
        out[name] = float(np.mean(vals))
    return out


def scene_fapu(scene, feature_points: dict) -> dict[str, float]:
    """The five FAPU distances (mm) a scene's feature points measure (:func:`fapu_from_points` of
    :func:`feature_point_positions`); KeyError, TypeError or ValueError when they do not resolve."""
    return fapu_from_points(feature_point_positions(scene, feature_points))
