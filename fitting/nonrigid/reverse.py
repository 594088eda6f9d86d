"""Scan-to-template claims for the non-rigid fit (the other half of a symmetric ICP).

Closest points from the template to the scan (``fitting.nonrigid.nricp``) cannot pull the template
over scan surface it does not cover.  The generic head's eyelids fold back into the orbit
at the eye's corners; on a subject whose eye opening is shorter, the template's fold sits
over skin the scanner saw (the outer canthus of seed 3's synthetic subject: 5 mm), and
every vertex near it already has a scan point close by, so nothing closes the fold.  Here
every scan point claims its closest template vertex instead, and a vertex claimed by
several points gets their mean: on ``slide`` vertices (the eyelids) the points themselves
(point-to-point: the fold's rim is pulled along the surface over the skin beside it), on
the others the points' tangent planes (no sliding).  Only plausible claims count: within
``max_dist``, the scan point not on a border and allowed to claim (``sample``: the fit
passes the skin-coloured points, so the eyeball seen through the opening does not pull the
lids shut), the vertex allowed data, normals within ``min_cos`` (any front-facing pair on
slide vertices: a fold's rim faces sideways).
"""

from __future__ import annotations

import numpy as np

__all__ = ["reverse_targets", "merge_reverse", "with_claims"]


def reverse_targets(Y: np.ndarray, Ny: np.ndarray, target, max_dist: float, min_cos: float,
                    mask: np.ndarray, sample: np.ndarray | None = None,
                    slide: np.ndarray | None = None):
    """Per-vertex scan-to-template data for template points Y (n, 3), unit normals Ny (n, 3).

    target : (P (M, 3), N (M, 3), border (M,) bool or None, tree) as in ``fitting.nonrigid.nricp``;
    mask : (n,) bool vertices that take claims; sample : indices of the scan points that
    may claim (None: all); slide : (n,) bool vertices claimed point-to-point (None: none).
    Returns (count (n,) float: claiming points per vertex, U (n, 3): their mean target, Y
    where unclaimed).
    """
    from scipy.spatial import cKDTree

    P, N, border, _ = target
    idx = np.arange(len(P)) if sample is None else np.asarray(sample, np.int64)
    n = len(Y)
    if len(idx) == 0 or not np.any(mask):
        return np.zeros(n), Y.copy()
    p, nrm = P[idx], N[idx]
    d, i = cKDTree(Y).query(p, distance_upper_bound=max_dist)
    ok = np.isfinite(d)
    i = np.where(ok, i, 0)
    cos = np.einsum("ij,ij->i", Ny[i], nrm)
    sl = np.zeros(n, bool) if slide is None else np.asarray(slide, bool)
    ok &= mask[i] & (cos > np.where(sl[i], 0.0, min_cos))
    if border is not None:
        ok &= ~border[idx]
    i, p, nrm = i[ok], p[ok], nrm[ok]
    r = np.einsum("ij,ij->i", p - Y[i], nrm)
    tgt = np.where(sl[i][:, None], p, Y[i] + r[:, None] * nrm)
    count = np.bincount(i, minlength=n).astype(float)
    U = np.zeros((n, 3))
    np.add.at(U, i, tgt)
    has = count > 0
    U[has] /= count[has, None]
    U[~has] = Y[~has]
    return count, U


def merge_reverse(w: np.ndarray, U: np.ndarray, count: np.ndarray, Ur: np.ndarray,
                  weight: float):
    """Template-to-scan weights w (n,) and targets U (n, 3) merged with the claims (count,
    Ur from :func:`reverse_targets`): a claimed vertex weighs ``weight`` times its share of
    claims over the mean claimed vertex's, so the density of the scan does not matter.
    Returns (weights (n,), targets (n, 3))."""
    has = count > 0
    if not has.any():
        return w, U
    wr = weight * count / count[has].mean()
    tot = w + wr
    Um = (w[:, None] * U + wr[:, None] * Ur) / np.maximum(tot, 1e-12)[:, None]
    return tot, np.where(tot[:, None] > 0, Um, U)


def with_claims(Y, Ny, target, max_dist, min_cos, rev: dict, w, U):
    """Weights w (n,) and targets U (n, 3) of the template-to-scan terms merged with the
    scan's claims; rev: {"mask", "sample", "slide", "weight"} as :func:`reverse_targets`
    and :func:`merge_reverse` take them."""
    count, Ur = reverse_targets(Y, Ny, target, max_dist, min_cos, rev["mask"], rev["sample"],
                                rev["slide"])
    return merge_reverse(w, U, count, Ur, rev["weight"])
