"""The grid painted on a subject's skin for the photo path: a coarse subset of the Face's edge loops.

It is a property of the generic head's topology, so it lives here, where both the synthetic
photo generator (``synth.grid``, the same definition) and the photo fit
(``fitting.photo.fit_photos``) can reach it.  :func:`generic_grid` is the grid the synthetic
subjects are painted with: seeded at the nose tip (feature point 9.3), every second loop.

Definition (what the photo-fitting work may rely on): an **edge loop** is a chain of Face
edges that runs straight through every regular vertex (4 edges, 4 quads), continuing at
each such vertex with the edge that shares no quad with the incoming one; loops end at
irregular or boundary vertices.  Two loops are **parallel neighbours** when one quad has a
side on each, opposite each other.  Starting from the loop through the seed vertex (the
nose tip, feature point 9.3, when given), loops are numbered by breadth-first distance in
the parallel-neighbour graph, and the **grid** is every loop whose distance is a multiple of
``step`` (2: every second loop, in both directions).  Grid **nodes** are the vertices where
grid edges meet from at least three sides (crossings and T-junctions): those are the points
the photo fit triangulates.  The result depends on the Face's topology alone, so it is the
same for every subject made from one generic head.
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["edge_loops", "grid_edges", "grid_nodes", "generic_grid"]


def _quads(face_sizes: np.ndarray, face_index: np.ndarray) -> np.ndarray:
    """(Q, 4) int64 vertex indices of the quads among the polygons."""
    starts = np.concatenate([[0], np.cumsum(face_sizes)[:-1]])
    q = starts[face_sizes == 4]
    return face_index[q[:, None] + np.arange(4)]


def edge_loops(face_sizes: np.ndarray, face_index: np.ndarray):
    """The Face's edges and the edge loop each belongs to.

    face_sizes (P,), face_index (sum,) int64 polygons (quads and others)
    returns edges (E, 2) int64 sorted vertex pairs (unique), loop (E,) int64 loop id,
    and neighbours: set of (loop a, loop b) parallel-neighbour pairs
    """
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    sizes = np.asarray(face_sizes, dtype=np.int64)
    index = np.asarray(face_index, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    pos = np.arange(len(index)) - np.repeat(starts, sizes)
    nxt = np.repeat(starts, sizes) + (pos + 1) % np.repeat(sizes, sizes)
    poly_of = np.repeat(np.arange(len(sizes)), sizes)
    half = np.stack([index, index[nxt]], axis=1)
    und = np.sort(half, axis=1)
    edges, half_edge = np.unique(und, axis=0, return_inverse=True)
    half_edge = half_edge.reshape(-1)
    n_v = int(index.max()) + 1 if len(index) else 0
    # a vertex is regular when 4 edges and 4 quads meet there (interior grid vertex)
    edge_deg = np.bincount(edges.ravel(), minlength=n_v)
    quad_corner = np.bincount(index[sizes[poly_of] == 4], minlength=n_v)
    poly_corner = np.bincount(index, minlength=n_v)
    regular = (edge_deg == 4) & (quad_corner == 4) & (poly_corner == 4)
    # at a corner (incoming edge e_in, outgoing e_out) of a polygon both edges share it;
    # at a regular vertex each edge is "adjacent" to two others and continues the fourth
    prev = np.repeat(starts, sizes) + (pos - 1) % np.repeat(sizes, sizes)
    e_out, e_in = half_edge, half_edge[prev]
    corner_v = index
    cont_a, cont_b = [], []
    adj: dict[int, list[int]] = {}
    for v, a, b in zip(corner_v.tolist(), e_in.tolist(), e_out.tolist()):
        if regular[v]:
            adj.setdefault(v, []).append((a, b))
    for v, pairs in adj.items():
        es = {e for p in pairs for e in p}
        touching = {e: set() for e in es}
        for a, b in pairs:
            touching[a].add(b)
            touching[b].add(a)
        for e in es:
            other = es - touching[e] - {e}
            if len(other) == 1:
                cont_a.append(e)
                cont_b.append(other.pop())
    n_e = len(edges)
    g = sp.coo_matrix((np.ones(len(cont_a)), (cont_a, cont_b)), shape=(n_e, n_e))
    _, loop = connected_components(g, directed=False)
    quads_he = half_edge.reshape(-1)[np.repeat(sizes == 4, sizes)].reshape(-1, 4)
    la, lb = loop[quads_he[:, [0, 1]]], loop[quads_he[:, [2, 3]]]
    pairs = np.stack([la.ravel(), lb.ravel()], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    neighbours = set(map(tuple, np.sort(pairs, axis=1).tolist()))
    return edges, loop.astype(np.int64), neighbours


def grid_edges(face_sizes: np.ndarray, face_index: np.ndarray, seed_vertex: int | None = None,
               step: int = 2) -> np.ndarray:
    """(G, 2) int64 sorted vertex pairs: the Face edges that carry paint (module docstring).

    seed_vertex : the vertex whose loops get distance 0 (default: the first polygon's first
                  vertex); every connected family of loops gets its own seed.
    step        : keep every step-th loop (>= 1)
    """
    if step < 1:
        raise ValueError(f"step must be >= 1, got {step}")
    edges, loop, neighbours = edge_loops(face_sizes, face_index)
    n_loops = int(loop.max()) + 1 if len(loop) else 0
    nbr: list[list[int]] = [[] for _ in range(n_loops)]
    for a, b in sorted(neighbours):
        nbr[a].append(b)
        nbr[b].append(a)
    dist = np.full(n_loops, -1, dtype=np.int64)
    seed = int(face_index[0]) if seed_vertex is None else int(seed_vertex)
    first = np.unique(loop[(edges == seed).any(axis=1)]).tolist()
    # seeds: the loops through the seed vertex, then the longest unreached loop, and so on
    length = np.bincount(loop, minlength=n_loops)
    order = [*first, *np.argsort(-length, kind="stable").tolist()]
    for s in order:
        if dist[s] >= 0:
            continue
        dist[s] = 0
        queue = deque([s])
        while queue:
            a = queue.popleft()
            for b in nbr[a]:
                if dist[b] < 0:
                    dist[b] = dist[a] + 1
                    queue.append(b)
    keep = dist[loop] % step == 0
    return edges[keep]


def grid_nodes(grid: np.ndarray, n_points: int) -> np.ndarray:
    """(N,) int64 vertices where at least three grid edges meet (crossings, T-junctions).

    grid : (G, 2) int64 from :func:`grid_edges`
    """
    deg = np.bincount(np.asarray(grid, dtype=np.int64).ravel(), minlength=n_points)
    return np.flatnonzero(deg >= 3)


def generic_grid(face, feature_points: dict | None = None, step: int = 2) -> np.ndarray:
    """(G, 2) int64 painted edges of a Face IndexedFaceSet of the generic topology, seeded at
    feature point 9.3 when it is a vertex of ``feature_points`` (as the synthetic photos are)."""
    fp = (feature_points or {}).get("9.3")
    seed = fp.vertex if fp is not None and getattr(fp, "vertex", None) is not None else None
    return grid_edges(face.face_sizes, face.face_index, seed_vertex=seed, step=step)
