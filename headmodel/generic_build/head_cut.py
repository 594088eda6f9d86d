"""Cutting the head and neck out of the hm08 ``body`` group along a clean neck edge loop.

The neck of hm08 is a stack of closed 42-vertex edge loops.  We walk the loops upwards
from the base of the neck along the front midline and keep the lowest one that no longer
flares into the trapezius (its half-width within ``flare`` of the narrowest neck loop).
The kept faces are the face-connected part above that loop, so the cut is exactly one
closed border: the neck stump is left open (a boundary, not capped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mhobj import BaseMesh
from .topology import edge_faces, face_components, trace_edge_loop, vertex_neighbours

__all__ = ["SubMesh", "submesh", "neck_loop", "cut_head", "loop_edges", "enclosed_vertices"]


@dataclass
class SubMesh:
    """Part of the base mesh, renumbered.

    points     : (V, 3) float64 (same unit as the base mesh it came from)
    faces      : (F, 4) int64 local vertex indices
    tex_points : (T, 2) float64 or None;  tex_faces (F, 4) int64 or None
    base_index : (V,) int64 base.obj vertex index of every local vertex (ascending)
    """

    points: np.ndarray
    faces: np.ndarray
    base_index: np.ndarray
    tex_points: np.ndarray | None = None
    tex_faces: np.ndarray | None = None


def submesh(base: BaseMesh, face_ids: np.ndarray, with_uv: bool = True) -> SubMesh:
    """The faces ``face_ids`` of ``base`` with vertices renumbered in ascending base order.

    Ascending base order (and faces in file order) makes the vertex order a pure function
    of the chosen faces, so every build numbers the vertices the same way.
    """
    face_ids = np.sort(np.asarray(face_ids, dtype=np.int64))
    gf = base.faces[face_ids]
    verts, local = np.unique(gf, return_inverse=True)
    out = SubMesh(base.vertices[verts].copy(), local.reshape(gf.shape), verts)
    if with_uv:
        tf = base.tex_faces[face_ids]
        tverts, tlocal = np.unique(tf, return_inverse=True)
        out.tex_points, out.tex_faces = base.uvs[tverts].copy(), tlocal.reshape(tf.shape)
    return out


def loop_edges(loop: list[int]) -> set[tuple[int, int]]:
    """Undirected (min, max) edges of a closed vertex loop."""
    return {(min(a, b), max(a, b)) for a, b in zip(loop, loop[1:] + loop[:1])}


def _ring_through(faces: np.ndarray, nb, V: np.ndarray, v: int, ef=None) -> list[int] | None:
    """The edge loop through ``v`` that leaves it along its most sideways (x) edge."""
    ns = sorted(nb[v])
    d = V[ns] - V[v]
    n = ns[int(np.argmax(np.abs(d[:, 0]) / np.linalg.norm(d, axis=1)))]
    return trace_edge_loop(faces, v, n, ef=ef, nb=nb)


def neck_loop(base: BaseMesh, y_range=(5.3, 6.2), flare: float = 1.12) -> list[int]:
    """Global vertex indices of the chosen neck loop, in order.

    y_range (decimetres) brackets the neck on the front midline; a loop qualifies if it is
    closed, has 42 vertices (the neck rings of hm08) and stays below the chin.
    """
    V = base.vertices
    body = base.faces[base.group_faces("body")]
    nb, ef = vertex_neighbours(body), edge_faces(body)
    vs = np.unique(body)
    front = vs[(np.abs(V[vs, 0]) < 1e-6) & (V[vs, 1] > y_range[0]) & (V[vs, 1] < y_range[1])
               & (V[vs, 2] > 0) & (V[vs, 2] < 0.9)]
    rings = []
    for v in front[np.argsort(V[front, 1])]:
        loop = _ring_through(body, nb, V, int(v), ef)
        if loop is not None and len(loop) == 42:
            rings.append(loop)
    if not rings:
        raise ValueError("base.obj: no closed neck loop found")
    half = np.array([np.abs(V[r, 0]).max() for r in rings])
    ok = np.flatnonzero(half <= flare * half.min())
    return rings[int(ok[0])]


def cut_head(base: BaseMesh, loop: list[int]) -> np.ndarray:
    """(k,) int64 sorted ``body`` face ids above the neck loop (the part holding the top of the head)."""
    fids = base.group_faces("body")
    body = base.faces[fids]
    lab = face_components(body, loop_edges(loop))
    top = int(np.argmax(base.vertices[body][:, :, 1].max(axis=1)))
    return np.sort(fids[lab == lab[top]])


def enclosed_vertices(faces: np.ndarray, loop: list[int], outside_vertex: int) -> np.ndarray:
    """(k,) int64 vertices on the side of closed ``loop`` not holding ``outside_vertex``, loop included.

    faces (F, 4) and vertex ids in one numbering (local or global).
    """
    lab = face_components(faces, loop_edges(loop))
    outside = {lab[i] for i in np.flatnonzero((faces == outside_vertex).any(axis=1))}
    inner = faces[~np.isin(lab, list(outside))]
    return np.union1d(np.unique(inner), loop)
