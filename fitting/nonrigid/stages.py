"""Setup and stages of :func:`fitting.nonrigid.nricp.nricp`: the scan target, the affine field's
fixed linear system, the scan's claims, and the optimal-step iterations of one stage of the
schedule.  Plain functions on arrays over the shared primitives of :mod:`fitting.nonrigid.nricp`
(correspondences, factor, PCG)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

# no import cycle: fitting.nonrigid.nricp imports this module only inside nricp()
from fitting.nonrigid.primitives import correspond, data_matrix, factor, landmark_rows, pcg, solve
from fitting.nonrigid.reverse import with_claims
from headmodel.geometry import vertex_normals

__all__ = ["AffineSystem", "scan_target", "colour_match", "affine_system", "reverse_claims",
           "initial_affines", "fitted_points", "run_stage", "step_system", "final_residual"]


class AffineSystem(NamedTuple):
    """What of the energy stays fixed over the schedule (K control nodes, n vertices).
    D               : (n, 4K) csr, row i holds W_ij [v_i 1] (template normalised by c, S)
    KtK             : (4K, 4K) csr, (M kron G)^T (M kron G), the stiffness term
    c               : (3,) float64 template centre (mm)
    S               : float, template diagonal (mm)
    scale           : float, n / K (stiffness per node, not per vertex)
    Dl              : (L, 4K) csr landmark rows of D, or None
    Lpos            : (L, 3) float64 landmark positions (mm), or None
    landmark_weight : float, beta
    """
    D: sp.csr_matrix
    KtK: sp.csr_matrix
    c: np.ndarray
    S: float
    scale: float
    Dl: sp.csr_matrix | None
    Lpos: np.ndarray | None
    landmark_weight: float


def scan_target(points, normals, border):
    """(P (M, 3) float64, N (M, 3) float64, border (M,) bool or None, KD-tree over the given
    points): the scan as the correspondences take it."""
    from scipy.spatial import cKDTree

    return (np.asarray(points, float), np.asarray(normals, float),
            None if border is None else np.asarray(border, bool), cKDTree(points))


def colour_match(P, colors, color_weight, color_stages):
    """(KD-tree over [P (M, 3), scaled scan colours (M, c)], scaled template colours (n, c))
    for the colour stages, or None when they are off."""
    from scipy.spatial import cKDTree

    if not (colors is not None and color_weight > 0 and color_stages > 0):
        return None
    Ct = color_weight * np.asarray(colors[1], float)
    return cKDTree(np.c_[P, Ct]), color_weight * np.asarray(colors[0], float)


def affine_system(V, graph, gamma, landmarks, landmark_weight) -> AffineSystem:
    """The fixed parts of every step for template V (n, 3) float64 on ``graph`` (a
    ControlGraph of K nodes); landmarks as :func:`fitting.nonrigid.nricp.nricp` takes them."""
    c = V.mean(axis=0)
    S = float(np.linalg.norm(np.ptp(V, axis=0)))
    Vh = np.c_[(V - c) / S, np.ones(len(V))]
    D = data_matrix(graph.W, Vh)
    K = len(graph.nodes)
    ne = len(graph.edges)
    M = sp.coo_matrix((np.r_[-np.ones(ne), np.ones(ne)], (np.r_[np.arange(ne), np.arange(ne)],
                       np.r_[graph.edges[:, 0], graph.edges[:, 1]])), shape=(ne, K)).tocsr()
    MG = sp.kron(M, sp.diags([1.0, 1.0, 1.0, gamma])).tocsr()
    KtK = (MG.T @ MG).tocsr()
    Dl, Lpos = landmark_rows(D, landmarks)
    # stiffness per node, independent of how many vertices each node carries
    return AffineSystem(D, KtK, c, S, len(V) / K, Dl, Lpos, landmark_weight)


def reverse_claims(mask, weight, stages, reverse_mask, points, slide, slide_stages) -> dict | None:
    """The scan's claims on its closest vertices (fitting.nonrigid.reverse) as
    :func:`fitting.nonrigid.nricp's stage_claims` takes them, or None when off.

    mask (n,) bool the vertices with a data term; weight float or (n,); stages int;
    reverse_mask (n,) bool or None; points (M,) bool or None; slide (n,) bool or None;
    slide_stages int or None (then ``stages``)
    """
    slide_stages = stages if slide_stages is None or slide is None else slide_stages
    if not (np.any(np.asarray(weight) > 0) and max(stages, slide_stages) > 0):
        return None
    return {"mask": mask if reverse_mask is None else mask & np.asarray(reverse_mask, bool),
            "sample": None if points is None else np.flatnonzero(points),
            "slide": slide, "weight": np.asarray(weight, float),
            "stages": (stages, slide_stages)}


def initial_affines(system: AffineSystem, K: int, init_points) -> np.ndarray:
    """(4K, 3) node affines to start from: the identity, or the smooth affine field closest
    to init_points (n, 3) float64 mm (a first guess of the fit)."""
    if init_points is None:
        return np.tile(np.vstack([np.eye(3), np.zeros((1, 3))]), (K, 1))
    D, c, S = system.D, system.c, system.S
    A = 0.05 * system.scale * system.KtK + D.T @ D
    return solve(A, D.T @ ((np.asarray(init_points, float) - c) / S))


def fitted_points(system: AffineSystem, X) -> np.ndarray:
    """(n, 3) mm: the template moved by the node affines X (4K, 3)."""
    return system.D @ X * system.S + system.c


def run_stage(X, system: AffineSystem, F, target, mask, claims, step, min_cos,
              colour, border_slack) -> tuple[np.ndarray, int]:
    """One stage of the schedule, step = (stiffness alpha, correspondences within max_dist mm, at
    most ``iters`` steps), from the node affines X (4K, 3): (X (4K, 3), solves made).

    F (m, 3) int64; target as :func:`scan_target`; mask (n,) bool vertices with a data term;
    claims the stage's reverse claims or None; colour as :func:`colour_match` or None
    """
    alpha, max_dist, iters = step
    # the stiffness and the factor's pattern stay over the stage: later steps only refine
    # the correspondences, so CG preconditioned with the first factor converges in a few
    lu = None
    solves = 0
    for _ in range(iters):
        Y = fitted_points(system, X)
        Ny = vertex_normals(Y, F)
        U, ok, _, _ = correspond(Y, Ny, target, max_dist, min_cos, colour, border_slack)
        w = (ok & mask).astype(float)
        if claims is not None:
            w, U = with_claims(Y, Ny, target, max_dist, min_cos, claims, w, U)
        A, rhs = step_system(system, w, U, alpha)
        if lu is None:
            lu = factor(A)
            X_new = lu.solve(rhs)
        else:
            X_new = pcg(A, rhs, X, lu)
        solves += 1
        step = float(np.abs(X_new - X).max())
        X = X_new
        if step < 1e-4:
            break
    return X, solves


def step_system(system: AffineSystem, w, U, alpha) -> tuple[sp.csr_matrix, np.ndarray]:
    """(A (4K, 4K) csr, rhs (4K, 3)): the normal equations of one step for data weights
    w (n,) float64 and targets U (n, 3) mm at stiffness alpha."""
    D, c, S = system.D, system.c, system.S
    A = alpha ** 2 * system.scale * system.KtK + D.T @ sp.diags(w) @ D
    rhs = D.T @ (w[:, None] * (U - c) / S)
    if system.Dl is not None:
        Dl = system.Dl
        beta2 = system.landmark_weight ** 2 * system.scale
        A = A + beta2 * (Dl.T @ Dl)
        rhs = rhs + beta2 * (Dl.T @ ((system.Lpos - c) / S))
    return A.tocsr(), rhs


def final_residual(Y, F, target, max_dist, min_cos, border_slack, mask) -> tuple[np.ndarray, np.ndarray]:
    """(residual (n,) mm point-to-plane, NaN without a valid correspondence; valid (n,) bool)
    of the fit Y (n, 3) on F (m, 3), only on the mask (n,) vertices."""
    _, ok, r, _ = correspond(Y, vertex_normals(Y, F), target, max_dist, min_cos, border_slack=border_slack)
    ok &= mask
    return np.where(ok, np.abs(r), np.nan), ok
