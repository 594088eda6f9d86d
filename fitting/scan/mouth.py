"""The mouth on a scan's profile where the lips meet: a narrow notch or a gap in the profile.

The profile's features (:mod:`fitting.scan.profile_reference`) are found on a smoothed curve
whose short gaps are bridged, so a closed mouth that the scanner sees as a slit (a row of
missing points between the lips, or a crease a millimetre or two wide) is smoothed away, and
the mouth is then only where the generic's curve best lays on the person's.  On faces whose
lips are flat or whose upper lip overhangs, that placement is weak (confidence under 0.5, so
no fit constraint) and the fit may fold the lips (docs/capture_registration.md, "The neutral
fit folds the mouth").  Here the unsmoothed profile of the dense scan is read for the slit
itself: a run of 1 mm height bins, a few millimetres long at most, that lies behind the lips
on both sides of it (or holds no scan at all) by at least ``SlitOptions.min_deficit``.  Only
the face's front counts (points near the smoothed profile, each bin's front its second most
forward point): a chin's underside, the neck and a scanner's stray points would otherwise
make slits of their own (the versions measured are in the doc).

    mouth_slit(P, N, profile, options)   -> (position (3,), confidence) or None
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SlitOptions", "mouth_slit", "BIN_PHASES"]

# the height bins are read at this many phases of their 1 mm grid
BIN_PHASES = 4


@dataclass(frozen=True)
class SlitOptions:
    """Settings of :func:`mouth_slit` (mm).

    band        : half-width of the profile band about the symmetry plane
    below_tip   : (near, far) heights under the nose tip searched for the mouth (an adult's
                  stomion lies 25-45 mm under the pronasale)
    side        : the lips' front is read this far (from, to) above and below a bin
    min_deficit : a bin this far behind both lips' fronts (or empty) is in the slit
    gap_deficit : the depth an empty bin counts as (a hole between two lips)
    max_run     : a longer run is no closed mouth's slit (an open mouth, a hole in the scan)
    full        : the deficit that makes confidence 1
    front_rank  : a bin's front is its points' front_rank-th most forward depth (outliers ignored)
    tube        : points farther than this from the smoothed profile are not the face's front
    max_step    : the two lips' fronts either side of a slit lie within this of each other (a
                  chin's underside above the neck, with a gap between, does not)
    """

    band: float = 4.0
    below_tip: tuple = (22.0, 55.0)
    side: tuple = (2, 4)
    min_deficit: float = 1.5
    gap_deficit: float = 3.0
    max_run: int = 6
    full: float = 3.0
    front_rank: int = 2
    tube: float = 5.0
    max_step: float = 8.0


def mouth_slit(P: np.ndarray, N: np.ndarray, profile, options: SlitOptions = SlitOptions()):
    """(position (3,) on the lips' front at the slit, confidence in [0, 1]) or None.

    P, N    : (S, 3) float64 dense scan points and unit normals (mm, the profile's frame)
    profile : the scan's :class:`fitting.scan.profile.Profile` with a nose tip
    """
    P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or N.shape != P.shape:
        raise ValueError(f"mouth_slit: points {P.shape} and normals {N.shape} do not agree")
    if "nose_tip" not in profile.features:
        return None
    o = options
    X = P - profile.plane_point
    a_tip = float((profile.features["nose_tip"][0] - profile.plane_point) @ profile.up)
    lo, hi = a_tip - o.below_tip[1] - o.side[1] - 1, a_tip - o.below_tip[0] + o.side[1] + 1
    a, b = X @ profile.up, X @ profile.facing
    sel = (np.abs(X @ profile.plane_normal) < o.band) & (N @ profile.facing > 0.0) & (a >= lo) & (a < hi)
    ca, cb = np.asarray(profile.curve_a, float), np.asarray(profile.curve_b, float)
    ok = np.isfinite(cb)
    if ok.sum() < 2 or sel.sum() < 20:
        return None
    # only the face's front: the smoothed profile bridges the slit, so a crease's points lie
    # within a few mm of it, while a chin's underside or the neck in the band lie far behind
    sel[sel] &= np.abs(b[sel] - np.interp(a[sel], ca[ok], cb[ok])) < o.tube
    # a slit about a bin wide shows as one only when the bins do not split it: read at four
    # phases of the 1 mm grid, the surest wins (otherwise a tenth of a millimetre of the nose
    # tip, which anchors the grid, could lose it: an ICT-FaceKit face, 0.74 to nothing)
    found = [_slit(_front(np.floor(a[sel] - start).astype(np.int64), b[sel], int(np.ceil(hi - start)), o), start,
                   a_tip, profile, o) for start in lo - np.arange(BIN_PHASES) / BIN_PHASES]
    found = [f for f in found if f is not None]
    return max(found, key=lambda f: f[1]) if found else None


def _front(k: np.ndarray, b: np.ndarray, n: int, o) -> np.ndarray:
    """(n,) the lips' front per bin: the ``o.front_rank``-th most forward depth b (S,) of the
    points in bin k (S,) int (the least forward when it holds fewer), so a stray point in front
    of the face (a scanner's outlier) does not raise it and make its neighbours look deep;
    -inf where the bin holds no point."""
    order = np.lexsort((b, k))
    k, b = k[order], b[order]
    count = np.bincount(k, minlength=n)
    start = np.r_[0, np.cumsum(count)[:-1]]
    front = np.full(n, -np.inf)
    have = count > 0
    front[have] = b[start[have] + count[have] - np.minimum(o.front_rank, count[have])]
    return front


def _slit(front: np.ndarray, lo: float, a_tip: float, profile, o: SlitOptions):
    """The deepest short run of bins behind both lips in the search window (see mouth_slit)."""
    n = len(front)
    s0, s1 = o.side
    deficit = np.zeros(n)
    lips = np.full(n, np.nan)
    for i in range(s1, n - s1):
        up, dn = front[i + s0:i + s1 + 1], front[i - s1:i - s0 + 1]
        if not (np.isfinite(up).any() and np.isfinite(dn).any()) or abs(up.max() - dn.max()) > o.max_step:
            continue
        lips[i] = min(up.max(), dn.max())
        deficit[i] = o.gap_deficit if not np.isfinite(front[i]) else lips[i] - front[i]
    heights = lo + np.arange(n) + 0.5
    window = (heights <= a_tip - o.below_tip[0]) & (heights >= a_tip - o.below_tip[1])
    inside = window & (deficit >= o.min_deficit)
    edges = np.diff(np.r_[0, inside.astype(np.int8), 0])
    runs = [(float(deficit[i:j].max()), i, j - 1)
            for i, j in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)) if j - i <= o.max_run]
    if not runs:
        return None
    score, i, j = max(runs, key=lambda r: r[0])
    c = (i + j) // 2
    pos = profile.plane_point + heights[c] * profile.up + lips[c] * profile.facing
    return pos, float(np.clip(score / o.full, 0.0, 1.0))
