"""The same point of a surface on two meshes of one topology.

Comparing a fitted head with its truth vertex by vertex would count a vertex that slid along
the skin as an error of the slide's length, so the accuracy measurements take each fitted
vertex's closest point on the truth surface instead.  Where two sheets of skin touch, the
closed lips or lids, the closest point can lie on the other sheet: an upper-lip vertex then
takes the lower lip's motion, 20-30 mm on a wide-open jaw, though the fit put it on the upper
lip.  :func:`point_to_surface_near` keeps the closest point on the part of the surface that
is near the vertex's own counterpart *along the mesh*, which the other sheet is not.
"""

from __future__ import annotations

import numpy as np

from headmodel.surface_distance import closest_on_triangles, point_to_surface
from headmodel.geometry import mesh_edges

__all__ = ["point_to_surface_near", "edge_graph"]

# graph distances are computed from this many sources at a time (memory: chunk x vertices)
_CHUNK = 256


def edge_graph(V, F):
    """(M, M) scipy CSR matrix of edge lengths of the triangle mesh (V (M, 3), F (T, 3))."""
    from scipy.sparse import coo_matrix

    V = np.asarray(V, dtype=np.float64)
    E = mesh_edges(np.asarray(F, dtype=np.int64))
    w = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    w = np.maximum(w, 1e-12)              # a zero weight would read as "no edge"
    n = len(V)
    G = coo_matrix((np.r_[w, w], (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])), shape=(n, n))
    return G.tocsr()


def point_to_surface_near(P, V, F, near, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closest point of P[i] on the triangles within mesh distance radius[i] of vertex near[i].

    P      : (N, 3) float64 query points (a fitted mesh's vertices, in the truth's frame)
    V, F   : (M, 3) float64, (T, 3) int64 the truth mesh
    near   : (N,) int64 vertex of V each query belongs to (its counterpart)
    radius : float or (N,) mm along the mesh's edges (an upper bound of the geodesic)
    returns dist (N,), closest (N, 3), tri (N,) int64 into F, bary (N, 3), as
    :func:`headmodel.surface_distance.point_to_surface`; where the unrestricted closest
    point already lies within reach it is kept unchanged.  A triangle is within reach when
    one of its corners is.
    """
    from scipy.sparse.csgraph import dijkstra

    P = np.asarray(P, dtype=np.float64)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    near = np.asarray(near, dtype=np.int64)
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(P),))
    if near.shape != (len(P),) or (len(near) and (near.min() < 0 or near.max() >= len(V))):
        raise ValueError(f"near must be (N,) vertex indices in [0, {len(V)}), got shape {near.shape}")
    dist, closest, tri, bary = point_to_surface(P, V, F)
    G = edge_graph(V, F)
    for lo in range(0, len(P), _CHUNK):
        idx = np.arange(lo, min(lo + _CHUNK, len(P)))
        D = dijkstra(G, indices=near[idx], limit=float(radius[idx].max()))
        reach = D <= radius[idx, None]
        ok = reach[np.arange(len(idx))[:, None], F[tri[idx]]].any(axis=1)
        for j in np.flatnonzero(~ok):
            i = idx[j]
            cand = np.flatnonzero(reach[j][F].any(axis=1))
            if len(cand) == 0:            # nothing within reach: keep the plain answer
                continue
            q = np.repeat(P[i][None], len(cand), axis=0)
            c, b = closest_on_triangles(q, V[F[cand, 0]], V[F[cand, 1]], V[F[cand, 2]])
            k = int(np.argmin(np.linalg.norm(c - P[i], axis=1)))
            dist[i], closest[i], tri[i], bary[i] = np.linalg.norm(c[k] - P[i]), c[k], cand[k], b[k]
    return dist, closest, tri, bary
