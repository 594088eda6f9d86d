"""The seed's fitting (section 3.2.1), used as the initialisation of non-rigid ICP.

1. a similarity alignment of the generic head on the landmark pairs (``landmark_similarity``);
2. vertical scaling, piecewise linear between the heights of the profile features, so the
   distances between chin, lips, nose base, nose bridge and forehead match the scan's
   (``vertical_knots``, ``scale_vertically``);
3. horizontal scaling per height band, so the head wraps around the facial part of the
   scan: the width of the generic face at each height becomes the scan's width there
   (``wrap_factors``, ``scale_horizontally``).

Everything happens in model coordinates (mm, y up, the face along +z, the symmetry plane
x = 0), where the scan has been brought by the inverse of the rigid part of step 1.
"""

from __future__ import annotations

import numpy as np

from fitting.rigid import umeyama

__all__ = ["landmark_similarity", "vertical_knots", "scale_vertically", "wrap_factors",
           "scale_horizontally"]


def landmark_similarity(generic: dict, scan: dict, weights: dict | None = None) -> np.ndarray:
    """(4, 4) similarity taking generic landmark positions onto the scan's.

    generic, scan : name -> (3,) positions (names in both are used; at least 3, not on a line)
    weights : name -> weight (e.g. detection confidence), default 1.
    """

    names = [k for k in generic if k in scan]
    if len(names) < 3:
        raise ValueError(f"need 3 landmark pairs for a similarity, have {names}")
    w = np.array([1.0 if weights is None else float(weights.get(k, 1.0)) for k in names])
    return umeyama(np.array([generic[k] for k in names]), np.array([scan[k] for k in names]),
                   np.maximum(w, 1e-6))


def vertical_knots(generic_y: dict, scan_y: dict, *, weights: dict | None = None,
                   min_gap_mm: float = 8.0, max_ratio: float = 1.35) -> tuple[np.ndarray, np.ndarray]:
    """Knots (from (K,), to (K,)) of the piecewise-linear height map, from feature heights.

    generic_y, scan_y : feature name -> height (mm); weights : name -> detection confidence
    (default 1 each).  Features closer than ``min_gap_mm`` on the generic are merged into the
    more confident one (a 1 mm detection error over a 4 mm gap would be a 25 % scale error).
    The knots kept are the chain of most total confidence in which no segment folds the map
    or is scaled by more than ``max_ratio``: a dynamic programme over the features sorted by
    height, so one wrong detection is dropped wherever it lies, instead of the lowest
    feature (a weak chin) being taken as the anchor every later one must agree with.
    """
    names = sorted((k for k in generic_y if k in scan_y), key=lambda k: generic_y[k])
    w = {k: float((weights or {}).get(k, 1.0)) for k in names}
    kept: list[str] = []
    for k in names:
        if kept and generic_y[k] - generic_y[kept[-1]] < min_gap_mm:
            if w[k] > w[kept[-1]]:
                kept[-1] = k
            continue
        kept.append(k)
    g = np.array([float(generic_y[k]) for k in kept])
    s = np.array([float(scan_y[k]) for k in kept])
    best, prev = np.array([w[k] for k in kept]), np.full(len(kept), -1)
    for i in range(len(kept)):           # a handful of features: O(K^2) is nothing
        for j in range(i):
            r = (s[i] - s[j]) / (g[i] - g[j])
            if 1.0 / max_ratio <= r <= max_ratio and best[j] + w[kept[i]] > best[i]:
                best[i], prev[i] = best[j] + w[kept[i]], j
    chain = []
    i = int(np.argmax(best)) if len(kept) else -1
    while i >= 0:
        chain.append(i)
        i = int(prev[i])
    chain = chain[::-1]
    return g[chain], s[chain]


def scale_vertically(Y: np.ndarray, knots_from: np.ndarray, knots_to: np.ndarray) -> np.ndarray:
    """Y (n, 3) with heights mapped piecewise linearly through the knots (K,), K >= 1;
    beyond the outer knots the map continues with slope 1 (the similarity's scale)."""
    Y = np.array(Y, dtype=np.float64, copy=True)
    if len(knots_from) == 0:
        return Y
    y = Y[:, 1]
    inside = np.interp(y, knots_from, knots_to)
    below = y < knots_from[0]
    above = y > knots_from[-1]
    inside[below] = knots_to[0] + (y[below] - knots_from[0])
    inside[above] = knots_to[-1] + (y[above] - knots_from[-1])
    Y[:, 1] = inside
    return Y


def _band_half_width(P: np.ndarray, z_cut: float, edges: np.ndarray, q: float) -> np.ndarray:
    """(B,) q-th percentile of |x| per height band of the points in front of z_cut (NaN if few)."""
    sel = P[:, 2] > z_cut
    y, ax = P[sel, 1], np.abs(P[sel, 0])
    k = np.digitize(y, edges) - 1
    out = np.full(len(edges) - 1, np.nan)
    for b in range(len(out)):  # ~20 bands, not a vertex loop
        v = ax[k == b]
        if len(v) >= 20:
            out[b] = np.percentile(v, q)
    return out


def wrap_factors(generic_surface: np.ndarray, scan_points: np.ndarray, *, z_cut: float,
                 y_range: tuple[float, float], band_mm: float = 10.0, q: float = 97.0,
                 limits: tuple[float, float] = (0.8, 1.25)) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal scale per height band so the generic face is as wide as the scan's.

    generic_surface (n, 3), scan_points (m, 3): model coordinates, roughly uniform samples
    of both surfaces; only points in front of ``z_cut`` (the facial part) count, and only
    heights within ``y_range`` (the face, chin to forehead).  Half-widths are taken over
    |x|, so a hole over one cheek leaves the other cheek to measure.
    returns (band centres (B,), factors (B,)), factors smoothed and clamped to ``limits``;
    bands the scan does not see get 1.
    """
    from scipy.ndimage import gaussian_filter1d

    edges = np.arange(y_range[0], y_range[1] + band_mm, band_mm)
    hg = _band_half_width(generic_surface, z_cut, edges, q)
    hs = _band_half_width(scan_points, z_cut, edges, q)
    f = np.where(np.isfinite(hg) & np.isfinite(hs), hs / np.where(np.isfinite(hg), hg, 1.0), 1.0)
    f = gaussian_filter1d(np.clip(f, *limits), 1.0, mode="nearest")
    return 0.5 * (edges[:-1] + edges[1:]), f


def scale_horizontally(Y: np.ndarray, centres: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Y (n, 3) with x scaled about the symmetry plane x = 0 by the factor interpolated at
    each point's height (held constant beyond the outer bands)."""
    Y = np.array(Y, dtype=np.float64, copy=True)
    if len(centres) == 0:
        return Y
    Y[:, 0] *= np.interp(Y[:, 1], centres, factors)
    return Y
