"""Reading the MakeHuman hm08 assets: base.obj groups, joint cubes, .target files.

base.obj is in decimetres, y up, the face looking along +z; vertex indices are global
over the file's ``v`` lines (0-based here), and every polygon of hm08 is a quad.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["BaseMesh", "read_base_obj", "read_target", "joint_position"]


@dataclass
class BaseMesh:
    """The whole hm08 base mesh.

    vertices  : (N, 3) float64 decimetres
    uvs       : (T, 2) float64
    faces     : (F, 4) int64 global vertex indices
    tex_faces : (F, 4) int64 indices into ``uvs``
    face_group: (F,) int64 index into ``groups``
    groups    : list of group names, in file order of first appearance
    """

    vertices: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray
    tex_faces: np.ndarray
    face_group: np.ndarray
    groups: list[str]

    def group_faces(self, name: str) -> np.ndarray:
        """(k,) int64 indices of the faces of group ``name`` (all its ``g`` blocks)."""
        if name not in self.groups:
            raise KeyError(f"base.obj has no group {name!r}")
        return np.flatnonzero(self.face_group == self.groups.index(name))

    def group_vertices(self, name: str) -> np.ndarray:
        """(n,) int64 sorted unique global vertex indices used by group ``name``."""
        return np.unique(self.faces[self.group_faces(name)])

    def groups_matching(self, prefix: str) -> list[str]:
        return [g for g in self.groups if g.startswith(prefix)]


def read_base_obj(path: str | Path) -> BaseMesh:
    """Parse base.obj (``v``, ``vt``, ``g``, quad ``f v/vt`` lines; others ignored)."""
    verts, uvs, faces, tfaces, fgroup = [], [], [], [], []
    groups: list[str] = []
    current = -1
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            tag, _, rest = line.partition(" ")
            if tag == "v":
                verts.append(rest.split())
            elif tag == "vt":
                uvs.append(rest.split())
            elif tag == "f":
                pairs = [p.split("/") for p in rest.split()]
                if len(pairs) != 4:
                    raise ValueError(f"{path}: expected quads, got a {len(pairs)}-gon")
                faces.append([p[0] for p in pairs])
                tfaces.append([p[1] for p in pairs])
                fgroup.append(current)
            elif tag == "g":
                name = rest.strip()
                if name not in groups:
                    groups.append(name)
                current = groups.index(name)
    return BaseMesh(
        vertices=np.array(verts, dtype=np.float64),
        uvs=np.array(uvs, dtype=np.float64),
        faces=np.array(faces, dtype=np.int64) - 1,
        tex_faces=np.array(tfaces, dtype=np.int64) - 1,
        face_group=np.array(fgroup, dtype=np.int64),
        groups=groups,
    )


def joint_position(base: BaseMesh, joint: str) -> np.ndarray:
    """(3,) decimetres: the centre of the joint cube ``joint-<joint>`` (mean of its 8 vertices)."""
    idx = base.group_vertices(f"joint-{joint}")
    if len(idx) != 8:
        raise ValueError(f"joint-{joint}: expected a cube of 8 vertices, got {len(idx)}")
    return base.vertices[idx].mean(axis=0)


def read_target(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """A MakeHuman .target file -> (index (k,) int64, offset (k, 3) float64 decimetres)."""
    rows = [ln.split() for ln in Path(path).read_text(encoding="utf-8").splitlines()
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    arr = np.array(rows, dtype=np.float64)
    return arr[:, 0].astype(np.int64), arr[:, 1:4]
