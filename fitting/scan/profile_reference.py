"""The generic head's profile as a reference for finding features on a scan's profile.

The generic head's feature points say where its chin, lips, nose and forehead are on its
profile curve.  A scan's profile curve is matched to it (a 2-D similarity, nose tip on nose
tip, searched over scale and tilt, then refined by ICP on the curves; of the scan's few
most prominent bumps the one it matches best is the nose tip); each feature is
carried over at the matched height and, for bumps and notches, snapped to the scan curve's
own extremum nearby.  This adapts the search to the generic's proportions instead of fixed
anthropometric windows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fitting.scan.profile import (Profile, features_on_curve, profile_frame, curve_window, nose_tip_candidates,
                             nose_tip_index, profile_curve)

__all__ = ["ReferenceProfile", "reference_profile", "features_from_reference"]


@dataclass
class ReferenceProfile:
    """The generic head's profile: curve_a, curve_b (B,) mm relative to its nose tip,
    heights: feature name -> a (mm above the nose tip) on that curve, and profile: the
    generic's own Profile (3-D feature positions, confidence 1)."""

    curve_a: np.ndarray
    curve_b: np.ndarray
    heights: dict
    profile: Profile | None = None


def reference_profile(P: np.ndarray, N: np.ndarray, features: dict | None = None, *,
                      guess_facing=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0)) -> ReferenceProfile:
    """Profile of the generic head from surface samples P (N, 3), normals N (N, 3).

    features : name -> position (3,) of known profile features (from the generic head's
    feature points); names missing are detected on the curve.
    """
    n, m, d, u, _ = profile_frame(np.asarray(P, float), np.asarray(N, float), guess_facing, up)
    a, b = profile_curve(P, m, u, d, n, normals=N)
    found = features_on_curve(a, b)
    heights = {k: v[0] for k, v in found.items()}
    for k, p in (features or {}).items():
        heights[k] = float((np.asarray(p) - m) @ u)
    ok = np.isfinite(b)
    if not np.isfinite(np.interp(heights["nose_tip"], a, b)):
        heights["nose_tip"] = float(a[nose_tip_index(a, b)])
    a0 = float(heights["nose_tip"])
    b0 = float(np.interp(a0, a[ok], b[ok]))
    feats = {k: (m + h * u + float(np.interp(h, a[ok], b[ok])) * d, 1.0) for k, h in heights.items()}
    prof = Profile(n, m, d, u, feats, a, b)
    return ReferenceProfile(a[ok] - a0, b[ok] - b0, {k: h - a0 for k, h in heights.items()}, prof)


def _procrustes_2d(X, Y, w):
    """Weighted similarity (s, R (2, 2), t (2,)) taking X (K, 2) onto Y (K, 2)."""
    w = w / w.sum()
    mx, my = w @ X, w @ Y
    xc, yc = X - mx, Y - my
    C = (yc * w[:, None]).T @ xc
    U, S, Vt = np.linalg.svd(C)
    D = np.diag([1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / (w @ np.einsum("ij,ij->i", xc, xc)))
    return s, R, my - s * R @ mx


def _match_curves(ref: ReferenceProfile, A: np.ndarray, B: np.ndarray):
    """Similarity (s, R, t) taking the reference curve (relative to its nose tip) onto the
    scan curve (A, B) (relative to the scan's nose tip), and the mean residual (mm)."""
    from scipy.spatial import cKDTree

    ok = np.isfinite(B)
    S = np.c_[A[ok], B[ok]]
    tree = cKDTree(S)
    lo = min(ref.heights.get("chin_bottom", -60.0), -40.0) - 10.0
    hi = max(ref.heights.get("forehead", 60.0), 40.0) + 10.0
    sel = (ref.curve_a > lo) & (ref.curve_a < hi)
    X = np.c_[ref.curve_a[sel], ref.curve_b[sel]]
    starts = []
    for sc in np.linspace(0.8, 1.25, 10):
        for th in np.radians(np.linspace(-24, 24, 9)):
            R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
            d, _ = tree.query(sc * X @ R.T)
            starts.append((float(np.minimum(d, 4.0).mean()), sc, R))
    best = None
    for _, sc, R in sorted(starts, key=lambda x: x[0])[:4]:  # refine the few best starts
        t = np.zeros(2)
        for _ in range(15):
            Y = sc * X @ R.T + t
            d, j = tree.query(Y)
            w = (d < 4.0).astype(float) + 1e-9
            s2, R2, t2 = _procrustes_2d(Y, S[j], w)
            sc, R, t = s2 * sc, R2 @ R, s2 * R2 @ t + t2
        Y = sc * X @ R.T + t
        d, _ = tree.query(Y)
        # only where the scan has a profile: a missing forehead is no misfit
        inside = (Y[:, 0] >= S[:, 0].min()) & (Y[:, 0] <= S[:, 0].max())
        res = float(np.median(d[inside])) if inside.any() else np.inf
        if best is None or res < best[3]:
            best = (sc, R, t, res)
    return best


# what each feature is on the curve: a forward bump, a notch, or only a place
_KIND = {"nose_tip": "max", "upper_lip": "max", "lower_lip": "max", "chin_boss": "max",
         "mouth": "min", "nose_bridge": "min"}


def _local_shift(Y: np.ndarray, A: np.ndarray, B: np.ndarray, h: float, half: float = 12.0,
                 reach: float = 10.0) -> tuple[float, float]:
    """Height shift (mm) that best lays the mapped reference curve Y (K, 2) around height h
    onto the scan curve (A, B), free depth offset; and the remaining mean misfit (mm)."""
    ok = np.isfinite(B)
    seg = Y[np.abs(Y[:, 0] - h) <= half]
    if len(seg) < 5 or ok.sum() < 5:
        return 0.0, np.inf
    best = (0.0, np.inf)
    for dlt in np.arange(-reach, reach + 0.25, 0.5):
        q = seg[:, 0] + dlt
        inside = (q >= A[ok][0]) & (q <= A[ok][-1])
        if inside.mean() < 0.8:
            continue
        diff = np.interp(q[inside], A[ok], B[ok]) - seg[inside, 1]
        cost = float(np.abs(diff - np.median(diff)).mean()) + 0.01 * abs(dlt)
        if cost < best[1]:
            best = (float(dlt), cost)
    return best


def features_from_reference(ref: ReferenceProfile, a, b):
    """name -> (height a, confidence): reference heights mapped by curve matching, each
    then moved by a local match of the reference curve around it (a person's proportions
    differ from the generic's: a short upper lip, a long chin) and, for bumps and
    notches, snapped to the nearest extremum of the scan curve."""
    # the most prominent bump is not always the nose (a hole's rim, a stray clump, a missed
    # nose tip): of the few most prominent, the one the generic's profile fits best
    best = None
    cands = nose_tip_candidates(a, b)
    # a pronasale is the nose's most forward point: a bump with the profile further forward 20
    # mm from it (a dorsal hump above the tip) is not one, however well the generic's curve lays
    # on it (the choice would be refused with confidence 0; ICT-FaceKit identity 17 was)
    standing = [i for i in cands if _prominence_conf(a - a[i], b - b[i]) > 0.0]
    for i in standing or cands:
        match = _match_curves(ref, a - a[i], b - b[i])
        if best is None or match[3] < best[1][3]:
            best = (i, match)
    i_n, (sc, R, t, res) = best
    A, B = a - a[i_n], b - b[i_n]
    # a person's profile differs from the generic's by a millimetre or two even where the
    # features correspond; only several millimetres mean the curves did not match
    fit_conf = float(np.exp(-(res / 2.5) ** 2))
    Y = sc * np.c_[ref.curve_a, ref.curve_b] @ R.T + t
    out = {}
    for name, h in ref.heights.items():
        j0 = int(np.argmin(np.abs(ref.curve_a - h)))
        ah = float(Y[j0, 0])
        dlt, cost = _local_shift(Y, A, B, ah)
        if np.isfinite(cost):
            ah += dlt
        idx = curve_window(A, B, ah - 2.5, ah + 2.5)
        if len(idx) == 0:
            continue
        conf = fit_conf * (float(np.exp(-(cost / 1.5) ** 2)) if np.isfinite(cost) else 0.5)
        kind = _KIND.get(name)
        if kind is not None:
            k = idx[np.argmax(B[idx])] if kind == "max" else idx[np.argmin(B[idx])]
            interior = idx[0] < k < idx[-1]
            ah = float(A[k]) if interior else ah
            conf *= 1.0 if interior else 0.7
        out[name] = (ah + a[i_n], conf)
    if "nose_tip" in out:
        # the one feature found on the scan alone: as sure as it is prominent, unless the
        # generic's profile does not fit around it (a good match is within ~1.2 mm; at 2 mm
        # the "nose" was a lip or a hole's rim)
        out["nose_tip"] = (out["nose_tip"][0], min(_prominence_conf(A, B), float(np.exp(-(res / 1.8) ** 2))))
    return out


def _prominence_conf(A: np.ndarray, B: np.ndarray, reach: float = 20.0) -> float:
    """Confidence (0..1) of the nose tip at A = 0: how far it stands out over the profile
    ``reach`` mm above and below it (8 mm or more: certain)."""
    ok = np.isfinite(B)
    around = [np.interp(x, A[ok], B[ok], left=np.nan, right=np.nan) for x in (-reach, reach)]
    around = [v for v in around if np.isfinite(v)]
    if not around:
        return 0.0
    return float(np.clip((np.interp(0.0, A[ok], B[ok]) - max(around)) / 8.0, 0.0, 1.0))
