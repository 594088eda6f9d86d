"""Piecewise-linear motion over interval borders: the arithmetic of the ADT synthesizer.

An Animation Definition Table moves a vertex by ``FAPU * sum_k w_k(F) * D_k`` where the
interval weights ``w_k(F)`` are the lengths of interval k covered between 0 and the
amplitude F (DESIGN.md, "The ADT text format"): for F >= 0 only the intervals above 0
count, for F < 0 only those below, and the two outermost intervals extend linearly past
the outer borders.  Everything here is a function of those weights, so the synthesizer,
its tests and the "best piecewise-linear answer" of the accuracy report share one rule.
"""

from __future__ import annotations

import numpy as np

from adt_synthesis.border_placement import curved_side_borders

__all__ = ["interval_weights", "evaluate_piecewise", "fit_displacements", "choose_borders",
           "best_piecewise_error"]


def _check_borders(borders) -> np.ndarray:
    b = np.asarray(borders, dtype=np.int64).reshape(-1)
    if len(b) < 2 or np.any(np.diff(b) <= 0) or np.count_nonzero(b == 0) != 1:
        raise ValueError(f"interval borders must be strictly increasing with exactly one 0, got {b.tolist()}")
    return b


def interval_weights(F, borders) -> np.ndarray:
    """Covered length of every interval for each amplitude.

    F       : (n,) float amplitudes in FAP units
    borders : (K+1,) int, strictly increasing, exactly one 0
    returns : (n, K) float64, w[i, k] = len([b_k, b_k+1] ∩ [0, F_i]) (or ∩ [F_i, 0] for F_i < 0),
              with the first and last interval unbounded outward
    """
    b = _check_borders(borders).astype(np.float64)
    F = np.asarray(F, dtype=np.float64).reshape(-1, 1)
    lo, hi = b[:-1].copy(), b[1:].copy()
    # outermost intervals extend linearly: open them up to +-inf on their outer side
    lo[0], hi[-1] = -np.inf, np.inf
    pos = np.clip(np.minimum(F, hi) - np.maximum(0.0, lo), 0.0, None)
    neg = np.clip(np.minimum(0.0, hi) - np.maximum(F, lo), 0.0, None)
    above = b[1:] > 0                      # intervals that F >= 0 walks through
    w = np.where(F >= 0, pos * above, neg * ~above)
    return w


def evaluate_piecewise(F, borders, D, fapu: float) -> np.ndarray:
    """Displacements at amplitudes F.

    F : (n,) amplitudes; borders : (K+1,); D : (V, K, 3) per-interval displacement per unit;
    returns (n, V, 3) = fapu * sum_k w_k(F) D[:, k]
    """
    W = interval_weights(F, borders)
    return fapu * np.einsum("nk,vkc->nvc", W, np.asarray(D, dtype=np.float64))


def fit_displacements(F, motion, borders, fapu: float) -> np.ndarray:
    """Least-squares interval displacements reproducing captured motion.

    F      : (n,) captured amplitudes (FAP units, any sign, no 0 needed: the neutral is implied)
    motion : (n, V, 3) capture minus neutral, model units
    returns: (V, K, 3) D such that fapu * W(F) @ D ≈ motion; exact when every interval has
             its own capture at its outer border (one capture per interval)
    Intervals no capture reaches get the slope of their inner neighbour (linear extension),
    so a single capture on one side of a bidirectional FAP gives a motion linear through 0.
    """
    F = np.asarray(F, dtype=np.float64).reshape(-1)
    motion = np.asarray(motion, dtype=np.float64)
    n, V = motion.shape[:2]
    b = _check_borders(borders)
    W = interval_weights(F, b) * fapu                      # (n, K)
    K = W.shape[1]
    used = np.abs(W).sum(axis=0) > 0
    if not used.any():
        return np.zeros((V, K, 3))
    sol, *_ = np.linalg.lstsq(W[:, used], motion.reshape(n, V * 3), rcond=None)
    D = np.zeros((K, V * 3))
    D[used] = sol
    D = _extend_unused(D, used, b)
    return D.reshape(K, V, 3).transpose(1, 0, 2)


def _extend_unused(D: np.ndarray, used: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Fill intervals without data: outward from 0, copy the inner neighbour's slope; an
    entire unused side mirrors the other side's innermost slope with the sign flipped
    (D is per unit of |F|, so motion linear through 0 has D(neg) = -D(pos))."""
    K = len(D)
    zero = int(np.flatnonzero(b == 0)[0])          # intervals zero.. are positive
    pos_idx, neg_idx = list(range(zero, K)), list(range(zero - 1, -1, -1))
    for side, other in ((pos_idx, neg_idx), (neg_idx, pos_idx)):
        if not side:
            continue
        if not any(used[k] for k in side):
            src = next((k for k in other if used[k]), None)
            if src is not None:
                D[side[0]] = -D[src]
                used = used.copy()
                used[side[0]] = True
            else:
                continue
        for i, k in enumerate(side):
            if not used[k] and i > 0:
                D[k] = D[side[i - 1]]
    return D


def choose_borders(amplitudes, *, bidirectional: bool, max_intervals: int = 3,
                   placement: str = "curved", motion: np.ndarray | None = None) -> np.ndarray:
    """Interval borders from captured amplitudes.

    amplitudes : (n,) captured FAP amplitudes (integers in FAP units)
    placement  : "curved": a side with no more captures than intervals gets its inner borders
                 between the captures where a table through them best follows the curved
                 motion they imply (:mod:`adt_synthesis.border_placement`); "captures": the
                 borders are the captured amplitudes themselves
    motion     : (n, V, 3) the captured displacements, same order as ``amplitudes``, for the
                 curved placement's model; None assumes quadratic motion
    returns    : (K+1,) int64 borders: 0 plus up to ``max_intervals`` borders per side, the
                 outermost at the outermost capture.  With more captures than intervals the
                 borders are captured amplitudes spread by rank.  A bidirectional FAP captured
                 on one side only gets the mirrored outer border, so its table moves both ways
                 (linearly on the uncaptured side).
    """
    if placement not in ("curved", "captures"):
        raise ValueError(f"placement must be 'curved' or 'captures', not {placement!r}")
    rounded = np.rint(np.asarray(amplitudes, dtype=np.float64)).astype(np.int64).reshape(-1)
    a = np.unique(rounded)
    a = a[a != 0]
    if len(a) == 0:
        raise ValueError("no non-zero capture amplitude to define interval borders")
    sides = []
    for sign in (-1, 1):
        s = np.sort(np.abs(a[np.sign(a) == sign]))
        if len(s) > max_intervals:
            # keep the outermost and spread the rest by rank: equal numbers of captures per interval
            pick = np.unique(np.rint(np.linspace(0, len(s) - 1, max_intervals + 1)[1:]).astype(int))
            s = s[pick]
        elif placement == "curved" and len(s):
            m = None if motion is None else np.stack([np.asarray(motion)[rounded == sign * v].mean(axis=0) for v in s])
            s = np.abs(curved_side_borders(s * sign, m))
        sides.append(s * sign)
    neg, pos = sides
    if bidirectional and len(neg) == 0:
        neg = -pos[-1:]
    if bidirectional and len(pos) == 0:
        pos = -neg[:1]
    return np.concatenate([np.sort(neg), [0], np.sort(pos)]).astype(np.int64)


def best_piecewise_error(F, motion, borders, fapu: float) -> np.ndarray:
    """Per-amplitude mean vertex error of the best piecewise-linear fit with these borders.

    F : (n,) amplitudes; motion : (n, V, 3) true motion; returns (n,) mean |error| over V.
    The reference an ADT built from a few captures is compared against.
    """
    D = fit_displacements(F, motion, borders, fapu)
    err = evaluate_piecewise(F, borders, D, fapu) - motion
    return np.linalg.norm(err, axis=2).mean(axis=1)
