"""The profile of a head scan: symmetry plane, profile line, nose tip and the profile features.

Following the seed (section 3.2.1), the features along the vertical profile line - chin,
lips, nose base, nose bridge, forehead - are found from the nose tip.  Steps:

1. facing direction: the mean normal of the front-facing points, iterated from +z (the
   scan is within ~30 degrees of frontal, y up);
2. symmetry plane: mirror the scan across a first plane (through the most forward point,
   across the facing direction) and ICP the mirror image onto the scan; the composition
   of mirror and ICP is the reflection across the symmetry plane (Tukey kernel, so a hole
   over one cheek does not tilt it), started from several yaws and rolls;
3. profile line: the band of forward-facing scan points near the plane, as a curve b(a)
   (a up, b forward, the outermost point per 1 mm bin, lone spikes and dips dropped,
   smoothed);
4. features: the nose tip is the bump most prominent over the curve 20 mm above and
   below it (with a reference, the best-matching of the three most prominent); the others
   are extrema of b or deepest points under chords, searched in anthropometric windows
   below and above it.

``fitting.scan.features.profile_features`` returns each feature's position and a confidence in [0, 1] (how
pronounced the extremum is); ``MPEG4_LABELS`` maps them to MPEG-4 feature points.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fitting.rigid import icp, reflection_matrix
from fitting.scan.cleaning import cell_ids

__all__ = ["Profile", "PROFILE_FEATURES", "MPEG4_LABELS", "facing_direction", "symmetry_plane",
           "profile_curve", "nose_tip_candidates", "nose_tip_index", "features_on_curve", "profile_frame",
           "curve_window"]

PROFILE_FEATURES = ("forehead", "nose_bridge", "nose_tip", "nose_base", "upper_lip", "mouth",
                    "lower_lip", "chin_boss", "chin_bottom")
# nose_bridge (nasion) has no single MPEG-4 point; forehead is the hairline by facial thirds
MPEG4_LABELS = {"nose_tip": "9.3", "nose_base": "9.15", "upper_lip": "8.1", "mouth": "2.2",
                "lower_lip": "8.2", "chin_boss": "2.10", "chin_bottom": "2.1", "forehead": "11.1"}


@dataclass
class Profile:
    """plane_normal, plane_point, facing, up : (3,) float64 (normal ~ the face's left, +x);
    features : name -> (position (3,), confidence); curve_a, curve_b : (B,) profile curve
    (mm up and forward from plane_point, NaN where the scan has no data)."""

    plane_normal: np.ndarray
    plane_point: np.ndarray
    facing: np.ndarray
    up: np.ndarray
    features: dict = field(default_factory=dict)
    curve_a: np.ndarray | None = None
    curve_b: np.ndarray | None = None
    symmetry: float = np.nan  # fraction of mirrored points landing on the scan

    def landmarks(self, min_confidence: float = 0.0) -> dict[str, np.ndarray]:
        """Feature name -> position (3,) for features at least this confident."""
        return {k: p for k, (p, c) in self.features.items() if c >= min_confidence}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def facing_direction(normals: np.ndarray, guess=(0.0, 0.0, 1.0), *, cone_deg: float = 60.0,
                     iterations: int = 5) -> np.ndarray:
    """(3,) unit mean of the normals (N, 3) within ``cone_deg`` of the running estimate."""
    d = _unit(guess)
    c = np.cos(np.radians(cone_deg))
    for _ in range(iterations):
        sel = normals @ d > c
        if sel.sum() < 10:
            break
        d = _unit(normals[sel].mean(axis=0))
    return d


def _subsample(P, N, voxel: float):
    _, first = np.unique(cell_ids(P, voxel), return_index=True)
    return P[first], N[first]


def _mirror_round(Ps, Ns, n, m, dist, tree, iterations: int = 20):
    """One mirror-ICP round: the refined plane (n, m) and the fraction of mirrored points
    landing within 2 mm of the scan (how symmetric the scan is about that plane)."""

    Rf = reflection_matrix(n, m)
    Q = Ps @ Rf[:3, :3].T + Rf[:3, 3]
    T, _ = icp(Q, Ps, Ns, max_dist=dist, iterations=iterations)
    S = T @ Rf
    _, vec = np.linalg.eigh(0.5 * (S[:3, :3] + S[:3, :3].T))
    n_new = _unit(vec[:, 0] * np.sign(vec[:, 0] @ n))
    c = Ps.mean(axis=0)
    m_new = 0.5 * (c + S[:3, :3] @ c + S[:3, 3])
    d, _ = tree.query(Q @ T[:3, :3].T + T[:3, 3], distance_upper_bound=2.0)
    return n_new, m_new, float(np.isfinite(d).mean())


def symmetry_plane(P: np.ndarray, N: np.ndarray, facing: np.ndarray, up=(0.0, 1.0, 0.0), *,
                   yaw_starts_deg=(-30.0, -15.0, 0.0, 15.0, 30.0),
                   roll_starts_deg=(-25.0, 0.0, 25.0)) -> tuple[np.ndarray, np.ndarray, float]:
    """Mirror-ICP symmetry plane of a head cloud P (N, 3) with normals N (N, 3).

    Mirror ICP converges only from within ~20 degrees, so it starts from planes turned
    about ``up`` by each of ``yaw_starts_deg`` and then about the turned facing by each of
    ``roll_starts_deg`` (a head tilted 30 degrees sideways is out of reach of the untilted
    starts), and keeps the most symmetric; two rounds on the front-facing points then
    refine it.
    returns (normal (3,) pointing to the face's left, point (3,) on the plane, the
    fraction of mirrored points that land on the scan)
    """
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation

    P6, N6 = _subsample(P, N, 6.0)
    best = None
    for yaw in yaw_starts_deg:
        R = Rotation.from_rotvec(np.radians(yaw) * _unit(up)).as_matrix()
        f = R @ facing
        # only what faces this way: a face is bilaterally symmetric, a skull also front/back
        front = N6 @ f > 0.2
        if front.sum() < 100:
            continue
        Ps, Ns = P6[front], N6[front]
        m = Ps[np.argsort(Ps @ f)[-20:]].mean(axis=0)
        tree = cKDTree(Ps)
        for roll in roll_starts_deg:
            n0 = Rotation.from_rotvec(np.radians(roll) * f).as_matrix() @ _unit(np.cross(up, f))
            # 10 iterations tell the basins apart (15 starts at 20 made the profile step 3x
            # slower); the refinement rounds below converge the winner
            n, m1, score = _mirror_round(Ps, Ns, n0, m, 20.0, tree, iterations=10)
            if abs(n @ n0) < np.cos(np.radians(35.0)):
                continue  # drifted to another plane: not this start's basin
            if best is None or score > best[2]:
                best = (n, m1, score, f)
    if best is None:
        raise ValueError("no symmetry plane found")
    n, m, score, f = best
    d = facing_direction(N6 - np.outer(N6 @ n, n), f)
    Ps, Ns = _subsample(P, N, 3.0)
    front = Ns @ d > 0.3
    if front.sum() > 50:
        Pf, Nf = Ps[front], Ns[front]
        tree = cKDTree(Pf)
        for dist in (8.0, 4.0):
            n, m, score = _mirror_round(Pf, Nf, n, m, dist, tree)
    return n, m, score


def profile_curve(P: np.ndarray, origin, up, facing, normal, *, normals: np.ndarray | None = None,
                  band: float = 10.0, bin_mm: float = 1.0, sigma_mm: float = 1.5,
                  spike_mm: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Outermost forward depth per height bin of the points within ``band`` of the plane.

    The band is wide on purpose: a face's horizontal sections are convex at the midline, so
    the most forward point per height is on the profile even when the plane is a few mm off.
    With ``normals`` (N, 3), points facing backwards are left out: on a whole-head scan the
    band also holds the back of the head, and a bin the front rows miss (scan rows aliasing
    with the bins on a level head, a hole) would otherwise take its depth from there.  A bin
    more than ``spike_mm`` behind or in front of the curve 1-3 bins above and below it both
    is dropped too (no profile feature is that sharp; a stray point or a missed row is).

    returns a (B,) heights (mm along up from origin), b (B,) depth along facing, NaN
    where there is no data (gaps up to 4 bins are bridged)
    """
    from scipy.ndimage import gaussian_filter1d

    X = P - origin
    sel = np.abs(X @ normal) < band
    if normals is not None:
        sel &= np.asarray(normals) @ facing > -0.5
    a, b = X[sel] @ up, X[sel] @ facing
    if len(a) < 20:
        raise ValueError("profile band has almost no points")
    lo = np.floor(a.min())
    k = ((a - lo) / bin_mm).astype(np.int64)
    nb = int(k.max()) + 1
    curve = np.full(nb, -np.inf)
    np.maximum.at(curve, k, b)
    curve[_spikes(curve, spike_mm)] = -np.inf
    grid = lo + (np.arange(nb) + 0.5) * bin_mm
    have = np.isfinite(curve)
    if have.sum() < 2:
        raise ValueError("profile band has almost no points")
    idx = np.arange(nb)
    filled = np.interp(idx, idx[have], curve[have])
    # bridge only short gaps: the nearest bins with data on either side
    last = np.maximum.accumulate(np.where(have, idx, -10 ** 9))
    nxt = np.minimum.accumulate(np.where(have, idx, 10 ** 9)[::-1])[::-1]
    ok = have | (nxt - last <= 5)
    smooth = gaussian_filter1d(filled, sigma_mm / bin_mm, mode="nearest")
    return grid, np.where(ok, smooth, np.nan)


def _spikes(curve: np.ndarray, spike_mm: float, reach: int = 3) -> np.ndarray:
    """(B,) bool: bins of curve (B,) (-inf: empty) more than spike_mm above or below the
    outermost of the 1..reach bins on each side, on both sides (an empty side: no test)."""
    nb = len(curve)
    pad = np.r_[np.full(reach, -np.inf), curve, np.full(reach, -np.inf)]
    above = np.max([pad[reach + j: reach + j + nb] for j in range(1, reach + 1)], axis=0)
    below = np.max([pad[reach - j: reach - j + nb] for j in range(1, reach + 1)], axis=0)
    both = np.isfinite(curve) & np.isfinite(above) & np.isfinite(below)
    with np.errstate(invalid="ignore"):
        hi = (curve > above + spike_mm) & (curve > below + spike_mm)
        lo = (curve < above - spike_mm) & (curve < below - spike_mm)
    return both & (hi | lo)


def _side(b: np.ndarray, k: int, sign: int) -> np.ndarray:
    """(B,) the curve b (B,) at bin i + sign * k, or where that bin has no data at the
    nearest bin with data between i + sign * k / 2 and i + sign * 2 k; NaN if none."""
    nb = len(b)
    out = np.full(nb, np.nan)
    idx = np.arange(nb)
    offsets = sorted(range(max(1, k // 2), 2 * k + 1), key=lambda o: (abs(o - k), -o))
    for o in offsets:
        j = idx + sign * o
        ok = np.isnan(out) & (j >= 0) & (j < nb)
        out[ok] = b[j[ok]]
    return out


def nose_tip_candidates(a: np.ndarray, b: np.ndarray, reach_mm: float = 20.0,
                        count: int = 3) -> list[int]:
    """Up to ``count`` bins of nose-tip candidates on a profile curve a, b (B,), most
    prominent first: the points most prominent over the curve ``reach_mm`` above and below
    them (the forehead may be as forward as the nose when the facing estimate tilts up, and
    the chin stands out over the neck, but only the nose stands out over both its
    neighbours), at least ``reach_mm`` apart.  Where a hole leaves no curve at ``reach_mm``
    the nearest curve beyond or before it counts: a curve ending at a hole's rim is no bump.
    """
    step = float(np.median(np.diff(a)))
    k = max(1, int(round(reach_mm / step)))
    with np.errstate(invalid="ignore"):
        prom = b - np.fmax(_side(b, k, 1), _side(b, k, -1))
        prom[b < np.nanmax(b) - 25.0] = np.nan  # the nose is among the most forward points
    out: list[int] = []
    order = np.argsort(np.where(np.isfinite(prom), -prom, np.inf))
    for i in order[:int(np.isfinite(prom).sum())]:
        if all(abs(a[i] - a[j]) >= reach_mm for j in out):
            out.append(int(i))
        if len(out) == count:
            break
    if not out:
        return [int(np.nanargmax(b))]
    # the chord's slope biases the prominence peak; the tip is the most forward point there
    return [_most_forward_near(a, b, i) for i in out]


def _most_forward_near(a, b, i, half_mm: float = 8.0) -> int:
    near = np.flatnonzero((np.abs(a - a[i]) <= half_mm) & np.isfinite(b))
    return int(near[np.argmax(b[near])])


def nose_tip_index(a: np.ndarray, b: np.ndarray, reach_mm: float = 20.0) -> int:
    """Bin of the nose tip on a profile curve a, b (B,): the most prominent of
    :func:`nose_tip_candidates`."""
    return nose_tip_candidates(a, b, reach_mm, 1)[0]


def curve_window(a, b, lo, hi):
    """Indices of the curve bins with data whose height a lies in [lo, hi] (mm)."""
    sel = (a >= lo) & (a <= hi) & np.isfinite(b)
    return np.flatnonzero(sel)


def _chord_depth(a, b, i0, i1):
    """Index of the deepest point of b below the chord between bins i0 and i1, and the depth."""
    lo, hi = sorted((i0, i1))
    idx = np.arange(lo, hi + 1)
    idx = idx[np.isfinite(b[idx])]
    if len(idx) < 3:
        return None, 0.0
    chord = b[lo] + (b[hi] - b[lo]) * (a[idx] - a[lo]) / (a[hi] - a[lo])
    depth = chord - b[idx]
    j = int(np.argmax(depth))
    return int(idx[j]), float(depth[j])


def _argmax_in(a, b, lo, hi):
    idx = curve_window(a, b, lo, hi)
    if len(idx) == 0:
        return None
    return int(idx[np.argmax(b[idx])])


def _conf(x: float, full: float) -> float:
    return float(np.clip(x / full, 0.0, 1.0))


def features_on_curve(a: np.ndarray, b: np.ndarray) -> dict[str, tuple[float, float]]:
    """name -> (height a, confidence) from the profile curve; windows in mm for adult heads."""
    out: dict[str, tuple[int, float]] = {}
    i_n = nose_tip_index(a, b)
    an = a[i_n]
    around = curve_window(a, b, an - 35, an + 35)
    ring = around[np.abs(a[around] - an) > 25]
    prom = b[i_n] - (np.max(b[ring]) if len(ring) else np.nanmin(b))
    out["nose_tip"] = (i_n, _conf(prom, 12.0))
    # mouth: the deepest notch between two forward bumps below the nose
    best = None
    for i in curve_window(a, b, an - 55, an - 18):
        up_i = _argmax_in(a, b, a[i] + 1, a[i] + 14)
        dn_i = _argmax_in(a, b, a[i] - 14, a[i] - 1)
        if up_i is None or dn_i is None:
            continue
        depth = min(b[up_i], b[dn_i]) - b[i]
        if best is None or depth > best[1]:
            best = (i, depth, up_i, dn_i)
    if best is None:
        return {"nose_tip": (an, out["nose_tip"][1])}
    i_m, depth, i_ul, i_ll = best
    out["mouth"] = (i_m, _conf(depth, 2.0))
    out["upper_lip"] = (i_ul, _conf(depth, 2.0))
    out["lower_lip"] = (i_ll, _conf(depth, 2.0))
    i_b, d_b = _chord_depth(a, b, i_n, i_ul)
    if i_b is not None:
        out["nose_base"] = (i_b, _conf(d_b, 4.0))
    # chin boss: forward bump below the mentolabial sulcus
    i_s = None
    idx = curve_window(a, b, a[i_ll] - 22, a[i_ll] - 4)
    if len(idx):
        i_s = int(idx[np.argmin(b[idx])])
    i_c = _argmax_in(a, b, a[i_ll] - 45, (a[i_s] if i_s is not None else a[i_ll] - 8) - 2)
    if i_c is not None:
        sulcus = b[i_c] - b[i_s] if i_s is not None else 0.0
        out["chin_boss"] = (i_c, _conf(sulcus, 2.0))
        # chin bottom: where the profile turns under the chin (slope 45 degrees)
        below = curve_window(a, b, a[i_c] - 40, a[i_c] - 1)[::-1]
        if len(below) > 2:
            slope = (b[i_c] - b[below]) / np.maximum(a[i_c] - a[below], 1e-9)
            steep = below[slope >= 1.0]
            if len(steep):
                out["chin_bottom"] = (int(steep[0]), 0.8)
            else:
                out["chin_bottom"] = (int(below[-1]), 0.3)
    # nose bridge: deepest under the chord from the nose tip to the forehead
    i_f = _argmax_in(a, b, an + 40, an + 95)
    if i_f is not None:
        i_nb, d_nb = _chord_depth(a, b, i_n, i_f)
        if i_nb is not None and a[i_nb] > an + 12:
            out["nose_bridge"] = (i_nb, _conf(d_nb, 5.0))
            if "nose_base" in out:
                # facial thirds: hairline to nasion ~ nasion to subnasale
                a_f = a[i_nb] + (a[i_nb] - a[out["nose_base"][0]])
                j = int(np.argmin(np.abs(a - a_f)))
                if np.isfinite(b[j]) and abs(a[j] - a_f) < 3:
                    out["forehead"] = (j, 0.5 * out["nose_bridge"][1])
    return {k: (float(a[i]), c) for k, (i, c) in out.items()}


def profile_frame(P, N, guess_facing, up):
    """(plane normal n, point on the plane m, facing d, up u, mirror rmse) of the points P (N, 3), normals N."""
    n, m, rmse = symmetry_plane(P, N, _unit(guess_facing), up)
    d = facing_direction(N - np.outer(N @ n, n), guess_facing)  # the facing within the plane
    d = _unit(d - (d @ n) * n)
    return n, m, d, _unit(np.cross(d, n)), rmse


