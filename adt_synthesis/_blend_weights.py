"""The blend weight between a rigid part and the still face, fitted to the capture scan.

:mod:`adt_synthesis.capture_rest` puts the part a capture moves furthest (a jaw) on the scan
as one rigid body.  How the skin between it and the still face follows is the person's: a
harmonic weight (1 on the part, 0 on the still face) is only the smoothest guess, and on the
hinge family of docs/capture_registration.md it left 5-8 mm on the lips and the jaw line,
85 % of the error at the widest opening.  Here each vertex moves by the fraction w_i of the
part's own screw motion (turned by w_i of its angle about its axis: interpolated rigid
motion, which keeps a lip on its arc, not a lerp of positions), and w is fitted to the scan
point-to-plane, Laplacian-smooth over the mesh, starting from the harmonic weight.  Vertices
the scan does not see (the inside of the mouth, holes) get no data term: the smoothness
carries them from their seen neighbours, and a weak pull keeps them near the harmonic value.

    screw_fraction(M, X, w)                 -> (V, 3) X moved by w of M's screw motion
    fitted_weights(X, F, M, w0, free, P, N)  -> (w (V,), info)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from headmodel.geometry import mesh_edges, vertex_normals

__all__ = ["WeightFit", "screw_fraction", "fitted_weights", "incidence"]


@dataclass(frozen=True)
class WeightFit:
    """Options of :func:`fitted_weights`.

    smooth        : Laplacian weight, relative to the data's median squared sensitivity (mm^2
                    per unit weight), so it does not depend on how far the part moved
    stay          : pull towards the harmonic start, relative the same way (unseen vertices)
    max_dist_mm   : a vertex farther from its nearest scan point is unseen this round
    min_cos       : ... or when the cosine between the scan normal there and the vertex's is
                    under this (0.5: over 60 degrees apart, the other lip seen from inside the mouth)
    iterations    : Gauss-Newton rounds (closest points found again each round)
    min_seen      : the fit is used only when the scan sees this share of the fitted vertices
                    at the end (:func:`adt_synthesis.capture_rest.fitted_blend`; else the
                    harmonic weight): the smoothness carries a weight from the seen skin to the
                    unseen, which is right round a mouth (pulling unseen vertices to the harmonic
                    value instead took the hinge family at 1080 from 0.28-0.37 to 0.41-0.46 mm)
                    but invents motion where most of the zone is unseen (synth_0005's
                    raise_b_midlip -400: 16 % seen, 0.46 -> 0.81 mm; every capture that gained
                    saw 37-68 %, docs/capture_registration.md)
    """

    smooth: float = 0.05
    stay: float = 0.002
    max_dist_mm: float = 3.0
    min_cos: float = 0.5
    iterations: int = 8
    min_seen: float = 0.3


def incidence(E: np.ndarray, n: int):
    """(len(E), n) csr: +1 at each edge's first vertex, -1 at its second; E (e, 2) int."""
    ne = len(E)
    rows = np.r_[np.arange(ne), np.arange(ne)]
    return sp.coo_matrix((np.r_[np.ones(ne), -np.ones(ne)], (rows, np.r_[E[:, 0], E[:, 1]])),
                         shape=(ne, n)).tocsr()


def _screw(M: np.ndarray):
    """(axis (3,) unit, angle rad, point on the axis (3,), slide along it mm) of the rigid M (4, 4)."""
    R, t = M[:3, :3], M[:3, 3]
    rv = Rotation.from_matrix(R).as_rotvec()
    th = float(np.linalg.norm(rv))
    if th < 1e-9:                      # a translation: any axis along it, no turn
        s = float(np.linalg.norm(t))
        return (t / s if s > 0 else np.array([1.0, 0.0, 0.0])), 0.0, np.zeros(3), s
    a = rv / th
    slide = float(a @ t)
    # the axis point c: (I - R) c = t - slide * a, solved in the plane normal to a
    c = np.linalg.lstsq(np.eye(3) - R, t - slide * a, rcond=None)[0]
    return a, th, c - (c @ a) * a, slide


def screw_fraction(M: np.ndarray, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(V, 3): each point of X (V, 3) moved by the fraction w (V,) of the rigid M's (4, 4)
    screw motion, turned by w * angle about its axis and slid w * slide along it; w = 1 is
    M itself, w = 0 leaves the point where it is."""
    a, th, c, slide = _screw(np.asarray(M, dtype=np.float64))
    w = np.asarray(w, dtype=np.float64)
    R = Rotation.from_rotvec(a[None] * (w * th)[:, None]).as_matrix()
    return np.einsum("nij,nj->ni", R, X - c) + c + (w * slide)[:, None] * a


def fitted_weights(X: np.ndarray, F: np.ndarray, M: np.ndarray, w0: np.ndarray, free: np.ndarray,
                   P: np.ndarray, N: np.ndarray, opts: WeightFit = WeightFit(), *, offset=None, border=None):
    """(w (V,) in [0, 1], info): the weight of :func:`screw_fraction` per vertex of X (V, 3)
    (mesh F (m, 3)) that puts the moved vertices (plus ``offset`` (V, 3), what is added to
    them, or None) on the scan P, N (S, 3) point to plane, Laplacian-smooth; ``free`` (V,)
    bool the vertices fitted, the rest kept at w0 (V,), the start.  ``border`` (S,) bool scan
    points that match nothing (a scan's edge).  info: seen (fraction of the free vertices the
    scan saw at the end), rms_mm (their point-to-plane residual), iterations."""
    X = np.asarray(X, dtype=np.float64)
    off = np.zeros_like(X) if offset is None else np.asarray(offset, dtype=np.float64)
    w = np.clip(np.asarray(w0, dtype=np.float64).copy(), 0.0, 1.0)
    free = np.flatnonzero(free)
    info = {"free": int(len(free)), "seen": 0.0, "rms_mm": None, "iterations": 0}
    if len(free) == 0:
        return w, info
    D = incidence(np.asarray(mesh_edges(F), dtype=np.int64), len(X))
    L = (D.T @ D).tocsr()
    Lff = L[free][:, free]
    tree = cKDTree(P)
    keep = np.ones(len(P), bool) if border is None else ~np.asarray(border, bool)
    h = w[free].copy()
    for it in range(opts.iterations):
        seen, r, j = _matches(screw_fraction(M, X, w) + off, F, free, tree, keep, N, opts)
        # the sensitivity of each residual to its weight, by a forward difference
        dY = (screw_fraction(M, X[free], w[free] + 1e-3) - screw_fraction(M, X[free], w[free])) / 1e-3
        J = np.where(seen, np.sum(N[j] * dY, axis=1), 0.0)
        scale = float(np.median(J[seen] ** 2)) if seen.any() else 1.0
        lam, mu = opts.smooth * scale, opts.stay * scale
        A = sp.diags(J * J + mu) + lam * Lff
        g = J * r + lam * (L[free] @ w) + mu * (w[free] - h)
        step = spsolve(A.tocsc(), -g)
        w[free] = np.clip(w[free] + step, 0.0, 1.0)
        info["iterations"] = it + 1
        if np.abs(step).max() < 1e-3:
            break
    seen, r, _ = _matches(screw_fraction(M, X, w) + off, F, free, tree, keep, N, opts)
    info.update(seen=float(seen.mean()), rms_mm=float(np.sqrt(np.mean(r[seen] ** 2))) if seen.any() else None)
    return w, info


def _matches(Y, F, free, tree, keep, N, opts):
    """(seen (f,) bool, point-to-plane residual (f,) mm, 0 where unseen, nearest scan point (f,))
    of the vertices ``free`` of Y (V, 3): a vertex is seen when its nearest scan point is
    within ``opts.max_dist_mm``, off the scan's edge, and faces its way (the inside of the
    mouth's nearest point is the other lip, turned away)."""
    dist, j = tree.query(Y[free])
    nv = vertex_normals(Y, F)[free]
    seen = (dist < opts.max_dist_mm) & keep[j] & (np.sum(nv * N[j], axis=1) > opts.min_cos)
    return seen, np.where(seen, np.sum(N[j] * (Y[free] - tree.data[j]), axis=1), 0.0), j
