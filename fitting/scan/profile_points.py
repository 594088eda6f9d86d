"""The generic head's profile points as the scan fit matches them: samples of its surface, the
positions of its profile features from its feature points, and two points beside the nose tip
that turn the symmetry planes onto each other."""

from __future__ import annotations


import numpy as np

from fitting.scan.profile import MPEG4_LABELS
from headmodel.feature_points import feature_point_positions
from headmodel.geometry import face_normals, triangle_areas

__all__ = ["surface_samples", "generic_profile_positions", "with_lateral"]



def surface_samples(V, F, n=60000, seed=0):
    """(n, 3) points uniformly on the mesh V (v, 3), F (f, 3), with their face normals (n, 3)."""

    rng = np.random.default_rng(seed)
    area = triangle_areas(V, F)
    tri = rng.choice(len(F), n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    A, B, C = V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]]
    return A + u[:, None] * (B - A) + v[:, None] * (C - A), face_normals(V, F)[tri]


def generic_profile_positions(scene, fps) -> dict:
    """Profile feature name -> generic position (3,) from the generic's feature points."""

    pos = feature_point_positions(scene, fps) if fps else {}
    out = {name: pos[lab] for name, lab in MPEG4_LABELS.items() if lab in pos}
    if "9.6" in pos and "9.7" in pos:
        out["nose_bridge"] = 0.5 * (pos["9.6"] + pos["9.7"])
    out.pop("forehead", None)  # 11.1 is the hairline; the curve's facial-thirds point is steadier
    return out


def with_lateral(feats: dict, prof) -> dict:
    """Add two points beside the nose tip along the symmetry plane's normal, so the
    similarity also turns the symmetry planes onto each other."""
    out = dict(feats)
    tip = feats["nose_tip"]
    out["_left"] = tip + 60.0 * prof.plane_normal
    out["_right"] = tip - 60.0 * prof.plane_normal
    return out
