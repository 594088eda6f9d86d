"""The last stage of the non-rigid fit (``fitting.nonrigid.nricp``): every vertex moved along its normal.

The control nodes' affines cannot follow detail finer than the node spacing; a small solve
for per-vertex heights along the normals (Laplacian-smoothed) recovers it without sliding.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
import scipy.sparse as sp

from fitting.nonrigid.primitives import correspond, solve
from fitting.nonrigid.reverse import with_claims
from headmodel.geometry import mesh_edges, vertex_normals
from headmodel.options import with_changes

__all__ = ["RefineOptions", "normal_refine", "normal_refine_unchecked"]


def _landmark_positions(Y, landmarks):
    ids = np.asarray(landmarks[0], dtype=np.int64)
    if ids.ndim == 1:
        return Y[ids]
    return np.einsum("lk,lkj->lj", np.asarray(landmarks[1], float), Y[ids])


@dataclass(frozen=True)
class RefineOptions:
    """The reverse claims and border matches of :func:`normal_refine_unchecked` (as in fitting.nonrigid.nricp)."""

    border_slack: object = None
    reverse: object = None


def normal_refine_unchecked(Y, F, target, mask, landmarks, steps, smooth, *, max_dist, min_cos,
                            options: RefineOptions | None = None, **changes):
    """The core of :func:`normal_refine` on prepared inputs (``target`` as fitting.nonrigid.stages.scan_target
    gives it), no checks: move vertices along their normals by heights h (n,) minimising
    sum w_i (h_i - r_i)^2 + smooth * sum_edges (h_a - h_b)^2 (+ landmarks, normal part)."""
    o = with_changes(RefineOptions, options, changes)
    border_slack, reverse = o.border_slack, o.reverse

    if steps <= 0:
        return Y
    n = len(Y)
    E = mesh_edges(F)
    ne = len(E)
    M = sp.coo_matrix((np.r_[-np.ones(ne), np.ones(ne)], (np.r_[np.arange(ne), np.arange(ne)],
                       np.r_[E[:, 0], E[:, 1]])), shape=(ne, n)).tocsr()
    L = (M.T @ M).tocsr()
    for _ in range(steps):
        Nv = vertex_normals(Y, F)
        _, ok, r, cos = correspond(Y, Nv, target, min(max_dist, 3.0), min_cos,
                                    border_slack=border_slack)
        ok &= mask
        # moving by h along the vertex normal changes the point-to-plane residual by h * cos
        w = np.where(ok, cos ** 2, 0.0)
        rr = np.where(ok, r / np.maximum(cos, min_cos), 0.0)
        if reverse is not None:
            # the claims as heights: the merged target's offset along the vertex normal
            w, U = with_claims(Y, Nv, target, min(max_dist, 3.0), min_cos, reverse, w,
                               Y + rr[:, None] * Nv)
            rr = np.einsum("ij,ij->i", U - Y, Nv)
        if landmarks is not None:
            # a landmark holds its nearest vertex (the heaviest barycentric weight) in height
            ids = np.asarray(landmarks[0], np.int64)
            if ids.ndim == 2:
                ids = ids[np.arange(len(ids)), np.argmax(np.asarray(landmarks[1]), axis=1)]
            lw = 100.0
            rl = np.einsum("ij,ij->i", np.asarray(landmarks[-1], float)
                           - _landmark_positions(Y, landmarks), Nv[ids])
            w[ids] += lw
            rr[ids] = (rr[ids] * (w[ids] - lw) + lw * rl) / w[ids]
        A = sp.diags(w + 1e-4) + smooth * L
        h = solve(A, w * rr)
        Y = Y + h[:, None] * Nv
    return Y


def normal_refine(Y: np.ndarray, F: np.ndarray, target_points: np.ndarray, target_normals: np.ndarray,
                  target_border: np.ndarray | None = None, *, steps: int = 3, smooth: float = 1.0,
                  max_dist: float = 3.0, min_cos: float = 0.5, mask: np.ndarray | None = None) -> np.ndarray:
    """Move the vertices of Y (n, 3), F (m, 3) along their normals onto the target cloud
    (M, 3) with unit normals (M, 3), smoothly (``smooth`` weights the height differences
    over edges); vertices without a valid correspondence follow their neighbours.
    returns (n, 3).  Only the normal part of a motion is measured: where the tangential
    part is known already (a prior), this corrects the rest without sliding.
    """
    from scipy.spatial import cKDTree

    P = np.asarray(target_points, float)
    target = (P, np.asarray(target_normals, float), target_border, cKDTree(P))
    mask = np.ones(len(Y), bool) if mask is None else np.asarray(mask, bool)
    return normal_refine_unchecked(np.asarray(Y, float), F, target, mask, None, steps, smooth,
                          max_dist=max_dist, min_cos=min_cos)
