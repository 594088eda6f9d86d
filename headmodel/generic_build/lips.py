"""Closing the residual lip gap along the whole inner lip contour.

MakeHuman's parting unit (used negatively) closes the lips on the midline, but the hm08
mouth opens wider towards the corners (up to ~0.9 mm).  Here every vertex of the contact
loop's upper half moves down, and of its lower half up, by half the local gap less the
goal (and both halves to their common depth); the motion spreads to the lips with a smoothstep over ``rings`` edge rings, each
vertex following its nearest contact vertex (so upper-lip vertices follow the upper half).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .topology import face_edges

__all__ = ["contact_halves", "close_lips"]


def contact_halves(points: np.ndarray, contact: list[int], faces: np.ndarray | None = None,
                   above: list[int] | None = None) -> tuple[list[int], list[int], int, int]:
    """(upper half, lower half, left corner, right corner) of the contact loop, corners excluded.

    While the lips are open the upper half is simply the higher one.  Once they are closed
    the two halves lie at the same height, so pass ``faces`` (F, k) and ``above``, vertices
    known to be on the upper lip (the upper vermilion): the upper half is the one fewer edges
    away from them.
    """
    L = list(contact)
    P = points[L]
    left, right = int(np.argmax(P[:, 0])), int(np.argmin(P[:, 0]))
    n = len(L)
    a = [L[(left + k) % n] for k in range(1, (right - left) % n)]
    b = [L[(right + k) % n] for k in range(1, (left - right) % n)]
    if faces is not None and above:
        e = face_edges(faces)
        g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(points),) * 2).tocsr()
        dist = sp.csgraph.dijkstra(g, directed=False, unweighted=True, indices=list(above), min_only=True)
        if dist[a].mean() > dist[b].mean():
            a, b = b, a
    elif points[a, 1].mean() < points[b, 1].mean():
        a, b = b, a
    return a, b, L[left], L[right]


def _interp(points, half, x, axis):
    order = np.argsort(points[half, 0])
    return np.interp(x, points[half, 0][order], points[half, axis][order])


def close_lips(points: np.ndarray, faces: np.ndarray, contact: list[int], goal: float = 0.05,
               rings: int = 3) -> np.ndarray:
    """points (V, 3), faces (F, 4), contact loop -> (V, 3) with the contact gap ~ ``goal`` mm."""
    up, lo, cl, cr = contact_halves(points, contact)
    d = np.zeros((len(points), 2))            # (dy, dz)
    gap_up = points[up, 1] - _interp(points, lo, points[up, 0], 1)
    gap_lo = _interp(points, up, points[lo, 0], 1) - points[lo, 1]
    d[up, 0] = -0.5 * np.maximum(gap_up - goal, 0.0)
    d[lo, 0] = 0.5 * np.maximum(gap_lo - goal, 0.0)
    # the halves also meet in depth: hm08's upper lip edge sits ~1.3 mm in front of the
    # lower one, a slot one sees into from below even with no vertical gap
    d[up, 1] = 0.5 * (_interp(points, lo, points[up, 0], 2) - points[up, 2])
    d[lo, 1] = 0.5 * (_interp(points, up, points[lo, 0], 2) - points[lo, 2])
    seeds = np.array(up + lo + [cl, cr])
    e = face_edges(faces)
    n = len(points)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    dist, _, src = sp.csgraph.dijkstra(g, directed=False, unweighted=True, indices=seeds,
                                       min_only=True, return_predecessors=True)
    t = np.clip(1.0 - dist / (rings + 1), 0.0, 1.0)
    t = t * t * (3 - 2 * t)
    ok = src >= 0
    out = np.array(points, dtype=np.float64, copy=True)
    out[ok, 1:] += d[src[ok]] * t[ok, None]
    return out
