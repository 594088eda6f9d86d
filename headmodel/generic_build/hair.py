"""The Hair cap: the scalp faces of the Face, lifted off the skin along the normals.

hm08's ``helper-hair`` is not a cap but 16 separate ribbons (guides for long hair falling
to the chest), so the cap is made from the scalp itself: the Face quads that reach above
the hairline, same vertex order as their Face vertices, each moved out along its normal by
a thickness that is a smooth function of the height over the hairline: full above
``ramp`` mm, zero on the hairline and slightly negative (inside the skin) below it.  So the
line where the cap leaves the skin follows the smooth hairline inside the quads instead of
stepping along their edges.  Faces touching an ear are left out.
"""

from __future__ import annotations

import numpy as np

from headmodel.geometry import vertex_normals

__all__ = ["hair_cap", "HAIR_THICKNESS_MM"]

HAIR_THICKNESS_MM = 6.0


def hair_cap(points: np.ndarray, faces: np.ndarray, tris: np.ndarray, height: np.ndarray,
             ears: np.ndarray, thickness: float = HAIR_THICKNESS_MM, ramp: float = 10.0):
    """points (V, 3), faces (F, 4), tris (T, 3) of the Face; height (V,) mm over the
    hairline; ears (V,) bool -> (cap points (n, 3), cap quads (m, 4), Face vertex of each
    cap vertex (n,), ascending)."""
    keep = (height[faces] > 0).any(axis=1) & ~ears[faces].any(axis=1)
    used, local = np.unique(faces[keep], return_inverse=True)
    normals = vertex_normals(points, tris)[used]
    t = thickness * np.clip(height[used] / ramp, -0.12, 1.0)
    t = np.where(ears[used], -0.12 * thickness, t)
    return points[used] + normals * t[:, None], local.reshape(-1, 4), used
