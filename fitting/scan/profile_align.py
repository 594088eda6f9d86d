"""A rigid pose from the face profile: where a model's profile features sit on a scan.

The neutral fit finds the scan's pose from profile features (nose tip, lips, chin, nose
bridge ...) matched against the generic head's.  An expression scan of the same person is
posed the same way against the fitted neutral, so captures taken in another head pose
still start their ICP near the answer.
"""

from __future__ import annotations

import numpy as np

from fitting.rigid import umeyama
from fitting.scan.features import profile_features
from fitting.scan.profile_points import surface_samples, with_lateral
from fitting.scan.profile_reference import reference_profile

__all__ = ["profile_pose"]


def profile_pose(V: np.ndarray, F: np.ndarray, positions: dict, P: np.ndarray, N: np.ndarray,
                 *, min_confidence: float = 0.3) -> np.ndarray | None:
    """(4, 4) rigid model -> scan pose, or None when the scan's profile is not found.

    V (n, 3), F (m, 3): the model's skin in model mm; positions: profile feature name ->
    (3,) on the model (fitting.scan.fit_scan._generic_profile_positions of its feature points);
    P, N (M, 3): the scan's points and unit normals in mm.
    """

    Pg, Ng = surface_samples(V, F, n=30000)
    ref = reference_profile(Pg, Ng, positions)
    try:
        sp = profile_features(P, N, ref)
    except ValueError:
        return None
    g = {k: p for k, (p, c) in ref.profile.features.items()}
    s = {k: p for k, (p, c) in sp.features.items() if c >= min_confidence and k in g}
    if "nose_tip" not in s or len(s) < 3:
        return None
    g = with_lateral({k: g[k] for k in s}, ref.profile)
    s = with_lateral(s, sp)
    conf = {k: c for k, (_, c) in sp.features.items()}
    keys = [k for k in sorted(s) if np.all(np.isfinite(s[k])) and np.all(np.isfinite(g[k]))
            and np.isfinite(conf.get(k, 1.0))]
    if len(keys) < 3:
        return None
    w = np.array([conf.get(k, 1.0) for k in keys])
    try:
        return umeyama(np.array([g[k] for k in keys]), np.array([s[k] for k in keys]), w, with_scale=False)
    except np.linalg.LinAlgError:
        return None
