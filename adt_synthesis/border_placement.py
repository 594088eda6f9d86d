"""Interval borders placed between the captures, so the table through them follows curved motion.

With n captures on a side and n intervals, the table that reproduces the captures is unique
for given borders.  With the borders *at* the captured amplitudes it is the chord polygon
through them, which for a curved motion lies on one side of the curve everywhere between the
captures.  Moving the inner borders off the captures keeps the captures reproduced exactly (the
system stays square) but lets the polygon cross the curve, as the best piecewise-linear answer
does.

Which borders?  The captures and the neutral (motion 0 at amplitude 0) imply a smooth
trajectory per vertex: the polynomial m(F) = sum_j c_j F^j, j = 1..n, through them.  Every table
through the captures reproduces the linear term exactly, so its error at amplitude F is
sum_{j>=2} e_j(F) c_j, where e_j is the error of the capture-interpolating table for F^j alone.
Summed over vertices, the mean squared error is trace(G S), with G_jl the mean of e_j e_l over
the captured range (a function of the borders only) and S_jl = sum_v c_vj . c_vl (of the motion
only), so a grid over the inner borders costs a few small products.  Without the motion the
model is a pure quadratic.  Near-ties (the error surface has two nearly equal basins for evenly
spaced captures) go to the borders whose table is closest to the least-squares best table for
the same borders.  Measured effect: docs/adt_accuracy.md ("Borders between the captures").
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["curved_side_borders"]

_N_DENSE = 96          # amplitudes per side the error is averaged over
_MAX_COND = 1e3        # refuse border sets that would amplify capture noise much
_TIE = 1.04            # squared error within 4 % (RMS within 2 %) counts as a tie


def curved_side_borders(captures, motion: np.ndarray | None = None) -> np.ndarray:
    """Borders for one side of 0 (without the 0), given that side's captures.

    captures : (n,) amplitudes of one sign, distinct, nonzero
    motion   : (n, V, 3) captured displacements in the same order, or None (quadratic model)
    returns  : (n,) int64 borders of that sign, sorted by |.|, the outermost at the outermost
               capture; a single capture, or captures with no room between them (spacing under
               4 units), give the captures themselves
    """
    amps = np.asarray(captures, dtype=np.float64).reshape(-1)
    sign = -1 if amps[0] < 0 else 1
    order = np.argsort(np.abs(amps))
    s = np.abs(amps[order])
    if len(s) < 2 or np.min(np.diff(np.r_[0.0, s])) < 4:
        return (sign * np.rint(s)).astype(np.int64)
    c = s / s[-1]
    S = _curvature(c, None if motion is None else np.asarray(motion, dtype=np.float64)[order])
    inner = _best_inner(tuple(np.round(c, 6)), S) * s[-1]
    out = np.rint(np.r_[inner, s[-1]])
    if np.any(np.diff(np.r_[0.0, out]) < 1):          # rounding collided: keep the captures
        out = np.rint(s)
    return (sign * out).astype(np.int64)


def _curvature(c: np.ndarray, motion: np.ndarray | None) -> np.ndarray:
    """(n-1, n-1) S of the module doc, trace 1; the quadratic model when the motion is None or
    linear in the amplitude."""
    n = len(c)
    quad = np.zeros((n - 1, n - 1))
    quad[0, 0] = 1.0
    if motion is None:
        return quad
    vander = c[:, None] ** np.arange(1, n + 1)[None, :]
    coef = np.linalg.solve(vander, motion.reshape(n, -1))[1:]       # (n-1, 3V) nonlinear terms
    S = coef @ coef.T
    tr = np.trace(S)
    return S / tr if tr > 1e-12 * max(float((motion ** 2).sum()), 1e-300) else quad


def _best_inner(caps: tuple[float, ...], S: np.ndarray) -> np.ndarray:
    """(n-1,) inner borders as fractions of the outermost capture: grid, then two refinements."""
    c, n = np.asarray(caps), len(caps)
    best = _pick(*_grid_errors(caps), S)
    for step in (0.01, 0.0025):
        offsets = np.stack(np.meshgrid(*[np.arange(-2, 3)] * (n - 1)), -1).reshape(-1, n - 1)
        local = best[None, :] + step * offsets
        gaps = np.diff(np.c_[np.zeros(len(local)), local, np.ones(len(local))], axis=1)
        local = local[np.all(gaps > 0.005, axis=1)]
        best = _pick(local, *_error_gram(local, c), S)
    return best


@lru_cache(maxsize=256)
def _grid_errors(caps: tuple[float, ...]):
    """The coarse grid and its Gram matrices (motion-independent, so cached per capture set)."""
    grid = _increasing(np.linspace(0.02, 0.98, 49), len(caps) - 1)
    return (grid, *_error_gram(grid, np.asarray(caps)))


def _pick(cands: np.ndarray, G: np.ndarray, G_best: np.ndarray, S: np.ndarray) -> np.ndarray:
    err = np.einsum("mjl,jl->m", G, S)
    best = np.maximum(np.einsum("mjl,jl->m", G_best, S), 1e-300)
    near = np.flatnonzero(err <= _TIE * err.min())
    return cands[near[np.argmin(err[near] / best[near])]]


def _increasing(grid: np.ndarray, k: int) -> np.ndarray:
    """(m, k) every strictly increasing k-tuple from grid."""
    mesh = np.stack(np.meshgrid(*[grid] * k, indexing="ij"), -1).reshape(-1, k)
    return mesh[np.all(np.diff(mesh, axis=1) > 0, axis=1)]


def _hat(borders: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(m, p, n) piecewise-linear basis at amplitudes a (p,) for borders (m, n), with 0
    implied first (value 0 there); the last interval extends linearly."""
    m, n = borders.shape
    b = np.c_[np.zeros(m), borders]                                    # (m, n + 1)
    j = np.clip((a[None, :, None] > b[:, None, 1:]).sum(-1), 0, n - 1)  # interval of each a
    lo, hi = np.take_along_axis(b, j, 1), np.take_along_axis(b, j + 1, 1)
    t = (a[None, :] - lo) / (hi - lo)
    H = np.zeros((m, len(a), n + 1))
    rows, cols = np.arange(m)[:, None], np.arange(len(a))[None, :]
    H[rows, cols, j] = 1 - t
    H[rows, cols, j + 1] = t
    return H[:, :, 1:]


def _error_gram(inner: np.ndarray, caps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(G, G_best), each (m, n-1, n-1): mean over the captured range of e_j e_l for the table
    through the captures, and for the least-squares best table with the same borders, for the
    monomials F^2..F^n; border sets with an ill-conditioned capture system get a huge G."""
    n = caps.size
    dense = np.linspace(0, 1, _N_DENSE + 1)[1:]
    borders = np.c_[inner, np.ones(len(inner))]
    Hc, Hd = _hat(borders, caps), _hat(borders, dense)                 # (m, n, n), (m, p, n)
    powers = np.arange(2, n + 1)
    cond = np.linalg.cond(Hc)
    ok = np.isfinite(cond) & (cond < _MAX_COND)
    x = np.zeros((len(inner), n, n - 1))
    x[ok] = np.linalg.solve(Hc[ok], np.broadcast_to(caps[:, None] ** powers, (ok.sum(), n, n - 1)))
    truth = dense[:, None] ** powers                                    # (p, n-1)
    e = np.einsum("mpn,mnj->mpj", Hd, x) - truth
    normal = np.einsum("mpn,mpk->mnk", Hd, Hd) + 1e-12 * np.eye(n)
    lsq = np.linalg.solve(normal, np.einsum("mpn,pj->mnj", Hd, truth))
    r = np.einsum("mpn,mnj->mpj", Hd, lsq) - truth
    G = np.einsum("mpj,mpl->mjl", e, e) / len(dense)
    G[~ok] = 1e300                       # finite, so that 0 entries of S keep it huge, not NaN
    return G, np.einsum("mpj,mpl->mjl", r, r) / len(dense)
