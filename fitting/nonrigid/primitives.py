"""The linear algebra and the correspondences every non-rigid ICP stage shares (a leaf: it imports
nothing of the package).

data_matrix / landmark_rows build the sparse rows of the energy, factor / solve / pcg solve it
(an LU reused as the preconditioner while the stiffness stays), correspond finds each vertex's
scan point and its weight."""

from __future__ import annotations


import numpy as np
import scipy.sparse as sp

__all__ = ["data_matrix", "landmark_rows", "factor", "solve", "pcg", "correspond"]



def data_matrix(W: sp.csr_matrix, Vh: np.ndarray) -> sp.csr_matrix:
    """D (n, 4K): row i holds W_ij [v_i 1] in columns 4j .. 4j+3."""
    Wc = W.tocoo()
    vals = Wc.data[:, None] * Vh[Wc.row]
    rows = np.repeat(Wc.row, 4)
    cols = (4 * Wc.col[:, None] + np.arange(4)).ravel()
    return sp.csr_matrix((vals.ravel(), (rows, cols)), shape=(W.shape[0], 4 * W.shape[1]))


def landmark_rows(D: sp.csr_matrix, landmarks) -> tuple[sp.csr_matrix, np.ndarray]:
    """Rows of D for landmarks given as (vertex ids (L,) or (L, 3) ids with bary (L, 3),
    positions (L, 3)): D_l (L, 4K), L (L, 3)."""
    if landmarks is None:
        return None, None
    ids, pos = landmarks[0], np.asarray(landmarks[-1], dtype=np.float64)
    ids = np.asarray(ids, dtype=np.int64)
    if ids.ndim == 1:
        return D[ids], pos
    bary = np.asarray(landmarks[1], dtype=np.float64)
    B = sp.csr_matrix((bary.ravel(), (np.repeat(np.arange(len(ids)), 3), ids.ravel())),
                      shape=(len(ids), D.shape[0]))
    return (B @ D).tocsr(), pos


def factor(A: sp.spmatrix):
    """An LU of the sparse square A (CSC), with its ``solve``."""
    from scipy.sparse.linalg import splu

    # symmetric positive definite: a symmetric ordering and no pivoting make SuperLU act
    # like a sparse Cholesky (3x fewer fill-ins than COLAMD here)
    return splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options=dict(SymmetricMode=True))


def solve(A: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """x with A x = rhs (rhs (n,) or (n, k)), by a fresh LU."""
    return factor(A).solve(rhs)


def pcg(A: sp.csr_matrix, rhs: np.ndarray, x0: np.ndarray, lu, tol: float = 1e-10,
         maxiter: int = 30) -> np.ndarray:
    """Solve A x = rhs (columns at once) by CG preconditioned with the factor ``lu`` of a
    nearby matrix (the same stiffness, earlier correspondences): a few iterations suffice."""
    x = x0.copy()
    r = rhs - A @ x
    z = lu.solve(r)
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    ref = np.einsum("ij,ij->j", rhs, rhs) + 1e-300
    for _ in range(maxiter):
        Ap = A @ p
        a = rz / np.maximum(np.einsum("ij,ij->j", p, Ap), 1e-300)
        x += a * p
        r -= a * Ap
        if np.all(np.einsum("ij,ij->j", r, r) < tol * ref):
            break
        z = lu.solve(r)
        rz_new = np.einsum("ij,ij->j", r, z)
        p = z + (rz_new / np.maximum(rz, 1e-300)) * p
        rz = rz_new
    return x


def correspond(Y, Ny, target, max_dist, min_cos, colour=None, border_slack=None):
    """Closest scan points of Y (n, 3) with normals Ny: (targets (n, 3) on the scan's tangent
    planes, valid (n,) bool, signed point-to-plane residual (n,), cosine between normals (n,)).
    colour: (tree over [P, scaled scan colours], scaled template colours (n, c)): the match
    is closest in position and colour together, and its target the matched point itself
    (colour fixes where along the surface a vertex belongs).
    border_slack: None rejects every match on a border point; a distance (mm) keeps those
    whose offset along the scan's tangent plane is below it (the vertex lies over the
    scanned side of the rim, not beyond it)."""
    P, N, border, tree = target
    if colour is None:
        d, j = tree.query(Y, distance_upper_bound=max_dist)
        ok = np.isfinite(d)
    else:
        _, j = colour[0].query(np.c_[Y, colour[1]], distance_upper_bound=3.0 * max_dist)
        ok = j < len(P)
        j = np.where(ok, j, 0)
        ok &= np.linalg.norm(P[j] - Y, axis=1) < max_dist
    j = np.where(ok, j, 0)
    n = N[j]
    r = np.einsum("ij,ij->i", P[j] - Y, n)
    cos = np.einsum("ij,ij->i", Ny, n)
    ok &= cos > min_cos
    if border is not None:
        off = border[j]
        if border_slack is not None:
            # a vertex beyond the rim has its closest point on the rim with a large tangential
            # offset; one over the scanned side (a sharp chin seen to its lower edge, the fit
            # still inside it) sits nearly on the rim point's normal line and needs its data
            tang = np.linalg.norm(P[j] - Y - r[:, None] * n, axis=1)
            off &= tang > border_slack
        ok &= ~off
    U = P[j] if colour is not None else Y + r[:, None] * n
    return U, ok, r, cos
