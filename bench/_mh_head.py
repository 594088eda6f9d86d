"""A stand-in generic head for the fitting bench and tests, cut from MakeHuman's base.obj.

Used only while data/generic_head/ does not exist: the Face (the body's skin above the
neck, quads), the two eyeballs under eye Transforms centred on MakeHuman's eye joints,
teeth, tongue and hair, in mm with the MPEG-4 axes (MakeHuman's own: y up, +z forward).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parents[2] / "shared" / "assets" / "makehuman"
_NECK_Y_DM = 6.2


@lru_cache(maxsize=2)
def _parse(path: str):
    V, groups, cur = [], {}, None
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("g "):
                cur = line.split()[1]
            elif line.startswith("f "):
                groups.setdefault(cur, []).append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return np.array(V) * 100.0, groups


def _ifs(name, V, polys):
    from headmodel.scenegraph import IndexedFaceSet

    used = np.unique(np.concatenate([np.asarray(p) for p in polys]))
    remap = -np.ones(len(V), np.int64)
    remap[used] = np.arange(len(used))
    sizes = np.array([len(p) for p in polys])
    index = remap[np.concatenate([np.asarray(p) for p in polys])]
    return IndexedFaceSet(name, V[used], sizes, index), used


def makehuman_head():
    """(Scene, joints dict name -> (3,) mm) of the stand-in head (Face ~4k vertices)."""
    from headmodel.scenegraph import Scene, Shape, Transform

    V, groups = _parse(str(ASSETS / "3dobjs" / "base.obj"))
    joint = {g: V[np.unique(np.concatenate(groups[g]))].mean(axis=0)
             for g in groups if g.startswith("joint-")}
    body = [p for p in groups["body"] if np.all(V[p, 1] > _NECK_Y_DM * 100)]
    face, _ = _ifs("Face", V, body)
    parts = {"Hair": ["helper-hair"], "Teeth": ["helper-upper-teeth", "helper-lower-teeth"],
             "Tongue": ["helper-tongue"]}
    children = [Shape("FaceShape", face)]
    for name, gs in parts.items():
        ifs, _ = _ifs(name, V, sum((groups[g] for g in gs), []))
        children.append(Shape(name + "Shape", ifs))
    for side, g in (("Left", "l"), ("Right", "r")):
        c = joint[f"joint-{g}-eye"]
        ifs, _ = _ifs(side + "Eye", V, groups[f"helper-{g}-eye"])
        ifs.points = ifs.points - c
        children.append(Transform(side + "EyeX", [Shape(side + "EyeShape", ifs)], translation=c))
    jaw = Transform("Jaw", [], center=joint["joint-jaw"])
    head = Transform("Head", children + [jaw], center=joint["joint-head"])
    return Scene([head]), joint


def head_surface(subdivide: int = 0):
    """Face skin as triangles: (V (n, 3) mm, F (m, 3) int64), optionally midpoint-subdivided."""
    import open3d as o3d

    scene, _ = makehuman_head()
    ifs = scene.node("Face")
    V, F = ifs.points, ifs.triangles()
    if subdivide:
        m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F))
        m = m.subdivide_midpoint(subdivide)
        V, F = np.asarray(m.vertices), np.asarray(m.triangles, dtype=np.int64)
    return V, F
