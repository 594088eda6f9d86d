"""Quad-mesh topology on plain arrays: edges, edge loops, components, boundary loops."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import scipy.sparse as sp

__all__ = ["face_edges", "edge_faces", "trace_edge_loop", "face_components",
           "vertex_components", "boundary_loops", "vertex_neighbours"]


def face_edges(faces: np.ndarray) -> np.ndarray:
    """(F, k) polygons -> (F*k, 2) directed edges (v_i, v_{i+1}) in face order."""
    faces = np.asarray(faces, dtype=np.int64)
    return np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)


def edge_faces(faces: np.ndarray) -> dict[tuple[int, int], list[int]]:
    """Undirected edge (min, max) -> list of face indices using it."""
    k = faces.shape[1]
    e = np.sort(face_edges(faces), axis=1)
    out: dict[tuple[int, int], list[int]] = defaultdict(list)
    for i, (a, b) in enumerate(e.tolist()):
        out[(a, b)].append(i // k)
    return out


def vertex_neighbours(faces: np.ndarray) -> dict[int, set[int]]:
    """Vertex -> set of vertices sharing an edge with it."""
    out: dict[int, set[int]] = defaultdict(set)
    for a, b in face_edges(faces).tolist():
        out[a].add(b)
        out[b].add(a)
    return out


def trace_edge_loop(faces: np.ndarray, a: int, b: int, max_len: int = 1000,
                    ef: dict | None = None, nb: dict | None = None) -> list[int] | None:
    """The quad edge loop through edge (a, b): vertices in order, or None if it does not close.

    At each valence-4 vertex the loop continues along the edge that shares no face with the
    edge it arrived by; it stops (None) at a vertex of another valence or at a border.
    """
    ef = edge_faces(faces) if ef is None else ef
    nb = vertex_neighbours(faces) if nb is None else nb
    loop = [a, b]
    while len(loop) < max_len:
        prev, cur = loop[-2], loop[-1]
        if len(nb[cur]) != 4:
            return None
        side = set()
        for f in ef.get((min(prev, cur), max(prev, cur)), []):
            q = faces[f].tolist()
            i = q.index(cur)
            side.update({q[i - 1], q[(i + 1) % len(q)]})
        side.discard(prev)
        rest = nb[cur] - side - {prev}
        if len(side) != 2 or len(rest) != 1:
            return None
        nxt = rest.pop()
        if nxt == loop[0]:
            return loop
        if nxt in loop:
            return None
        loop.append(nxt)
    return None


def _adjacency_components(n: int, pairs: np.ndarray) -> np.ndarray:
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return sp.csgraph.connected_components(g, directed=False)[1]


def vertex_components(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """(V,) int component label of every vertex, connected through polygon edges."""
    return _adjacency_components(n_vertices, face_edges(faces))


def face_components(faces: np.ndarray, blocked: set[tuple[int, int]] = frozenset()) -> np.ndarray:
    """(F,) int component label of every face; faces connect across shared edges not in ``blocked``.

    blocked holds undirected edges as (min, max) tuples.
    """
    pairs = []
    for e, fs in edge_faces(faces).items():
        if e in blocked:
            continue
        for i in range(1, len(fs)):
            pairs.append((fs[0], fs[i]))
    pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    return _adjacency_components(len(faces), pairs)


def boundary_loops(faces: np.ndarray) -> list[list[int]]:
    """Closed loops of border edges (edges used by exactly one face), each in order.

    Works for manifold borders (each border vertex on exactly two border edges).
    """
    e = face_edges(faces)
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    border = e[cnt[inv.ravel()] == 1]
    nxt = {}
    for a, b in border.tolist():
        if a in nxt:
            raise ValueError(f"non-manifold border at vertex {a}")
        nxt[a] = b
    loops, seen = [], set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        loops.append(loop)
    return loops
