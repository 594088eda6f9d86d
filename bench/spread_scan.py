"""The scan-cleaning and profile tests' remaining single-draw figures, their draw from a seed.

Cases of bench/threshold_spread.py (which documents them and how to run them); each takes a
seed and returns the figures its test bounds.  Seed 1 is the test's own draw.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from _test_modules import test_module as _test_module
from fitting.scan.cleaning import ScanCloud, working_cloud
from fitting.scan.clutter import clutter_mask
from fitting.scan.features import profile_features
from fitting.scan.profile import facing_direction, symmetry_plane
from fitting.scan.profile_reference import reference_profile


def profile_rest(seed: int) -> dict:
    """test_profile's frontal plane, the reference profile's mouth and the missed rows' curve
    depth (the figures the ``profile`` case leaves out); head_like's jitter from seed - 1."""
    t = _test_module("fitting/scan/test_profile.py")
    P, N, tip, mouth = t.head_like(seed=seed - 1)
    n, m, score = symmetry_plane(P, N, facing_direction(N))
    # shortfalls from 1, so that the printed digits show them
    out = {"frontal: 1 - |n_x|": float(1.0 - abs(n[0])), "frontal: |m_x| mm": float(abs(m[0])), "frontal: score": float(score)}
    ref = reference_profile(P, N, {"nose_tip": tip, "mouth": mouth})
    Q, M, R, tv = t._posed(P * 1.05, N, (0, 20, 0))
    prof = profile_features(Q, M, ref)
    out["reference: mouth mm"] = float(np.linalg.norm(prof.features["mouth"][0] - (R @ (1.05 * mouth) + tv)))
    # the failure the bound guards: a reference whose mouth is marked 5 mm off carries that over
    bad = reference_profile(P, N, {"nose_tip": tip, "mouth": mouth + [0.0, 5.0, 0.0]})
    out["reference marked 5 mm up: mouth mm"] = float(np.linalg.norm(profile_features(Q, M, bad).features["mouth"][0]
                                                                     - (R @ (1.05 * mouth) + tv)))
    rows = [(c, c + 1.6) for c in (12.0, 24.0, 36.0, 48.0, 60.0)]
    Pm, Nm, tipm = t.closed_head(rows, seed=seed - 1)
    for name, r in (("plain", None), ("reference", ref)):
        prof = profile_features(Pm, Nm, r)
        a_tip, b_tip = (tipm - prof.plane_point) @ prof.up, (tipm - prof.plane_point) @ prof.facing
        near = np.abs(prof.curve_a - a_tip) < 70.0
        # how far the deepest bin near the tip sits behind it: the bound is 50 mm
        out[f"missed rows, {name}: depth behind tip mm"] = float(b_tip - np.nanmin(prof.curve_b[near]))
    return out


def stray_returns(seed: int) -> dict:
    """test_cleaning's stray returns in front of a dome [rng 1; seed s draws rng s]."""
    t = _test_module("fitting/scan/test_cleaning.py")
    V, _ = t._dome(n=200)
    N = np.tile([0.0, 0.0, 1.0], (len(V), 1))
    rng = np.random.default_rng(seed)
    k = rng.choice(len(V), len(V) // 20, replace=False)
    S = V[k] + [0.0, 0.0, 1.0] * rng.uniform(5.0, 80.0, len(k))[:, None]
    w = working_cloud(ScanCloud(np.vstack([V, S]), np.vstack([N, N[k]])), 1.5)
    d, _ = cKDTree(V).query(w.points)
    plain = working_cloud(ScanCloud(V, N), 1.5)
    return {"strays kept / strays": float(np.sum(d > 3.0) / len(S)),
            "1 - surface kept / plain": float(1.0 - (len(w) - np.sum(d > 3.0)) / len(plain))}


def clutter_bare(seed: int) -> dict:
    """test_clutter's bare head, kept whole [surface samples seed 4; seed s samples s + 3]."""
    t = _test_module("fitting/scan/test_clutter.py")
    return {"1 - bare head kept": float(1.0 - clutter_mask(t._head_points(seed=seed + 3) / 1000.0).mean())}
