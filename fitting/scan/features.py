"""The profile features of a head scan: its symmetry plane and profile line (fitting.scan.profile),
then the features along the line, carried over from the generic head's reference profile
(fitting.scan.profile_reference) or searched in anthropometric windows."""

from __future__ import annotations


import numpy as np

from fitting.scan.profile import Profile, features_on_curve, profile_curve, profile_frame
from fitting.scan.profile_reference import features_from_reference

__all__ = ["profile_features"]


def profile_features(P: np.ndarray, N: np.ndarray, reference=None, *,
                     guess_facing=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0)) -> Profile:
    """Symmetry plane, profile curve and profile features of a head scan.

    P : (N, 3) float64 mm, N : (N, 3) unit outward normals; the head within ~30 degrees of
    frontal (y up, facing +z).  With a ``reference`` (the generic head's profile, a
    :class:`fitting.scan.profile_reference.ReferenceProfile`) the
    features are the reference's, carried over by matching the curves; without, they are
    searched in adult anthropometric windows.  ValueError when no profile can be found.
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    n, m, d, u, rmse = profile_frame(P, N, guess_facing, up)
    a, b = profile_curve(P, m, u, d, n, normals=N)
    if np.sum(np.isfinite(b)) < 30:
        raise ValueError("the scan's profile line is too short to be a face")
    if reference is not None:
        feats = features_from_reference(reference, a, b)
    else:
        feats = features_on_curve(a, b)
    out = {}
    have = np.flatnonzero(np.isfinite(b))
    for name, (ai, conf) in feats.items():
        # the depth of the nearest bin with data (a feature's height may sit at a gap's edge)
        j = have[np.argmin(np.abs(a[have] - ai))]
        if abs(a[j] - ai) <= 3.0:
            out[name] = (m + ai * u + b[j] * d, conf)
    return Profile(n, m, d, u, out, a, b, rmse)
