"""Opening the MakeHuman eyelids to the MPEG-4 neutral (lids tangent to the iris).

MakeHuman's "opened-up" unit pushes the inner lid margin forward, so the inner margin
loop then becomes the visible edge and the opening does not grow.  Instead each lid is
rotated about the horizontal axis through the eyeball centre: every vertex keeps its
distance from the centre, so the lid slides over the eyeball the way a real lid does.
The angle is full on the margin and inside it (the socket), fades to 0 over ``rings``
edge rings outwards, and along the lid follows |sin(phi)| (phi the angle around the eye
in the x-y plane), so the eye corners stay put.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .head_cut import enclosed_vertices
from .topology import face_edges

__all__ = ["lid_weights", "shift_lids"]


def _ring_distance(n: int, faces: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """(n,) edge-ring count from the seed vertices (inf where unreachable)."""
    e = face_edges(faces)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    return sp.csgraph.dijkstra(g, directed=False, unweighted=True, indices=seeds, min_only=True)


def lid_weights(points: np.ndarray, faces: np.ndarray, margin: list[int], centre: np.ndarray,
                outside_vertex: int, rings: int = 5, inner: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex rotation weights (upper (V,), lower (V,)) in [0, 1] for one eye.

    points (V, 3) mm, faces (F, 4) local ids, margin: the lid margin loop (local ids),
    outside_vertex: any vertex outside the eye (e.g. the top of the head).
    inner: weight of the vertices inside the margin (its inner loop and the socket), below 1
    so the margin strip keeps tilting up towards the eyeball and stays front-facing.
    """
    socket = np.setdiff1d(enclosed_vertices(faces, margin, outside_vertex), margin)
    r = _ring_distance(len(points), faces, np.asarray(margin))
    radial = np.clip(1.0 - r / rings, 0.0, 1.0)
    radial = radial * radial * (3 - 2 * radial)          # smoothstep: no crease at the last ring
    radial[socket] = inner
    rel = points[:, :2] - centre[:2]
    s = rel[:, 1] / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)   # sin(phi)
    return radial * np.clip(s, 0, None), radial * np.clip(-s, 0, None)


def shift_lids(points: np.ndarray, w_up: np.ndarray, w_low: np.ndarray,
               up_mm: float, low_mm: float) -> np.ndarray:
    """Move the upper lid up by up_mm * w_up and the lower lid down by low_mm * w_low.

    points (V, 3) -> (V, 3).  The lid margin's inner loop lies inside the eyeball, so the
    visible edge is where the margin strip enters the eyeball: it stays on the eyeball.
    """
    out = np.array(points, dtype=np.float64, copy=True)
    out[:, 1] += up_mm * w_up - low_mm * w_low
    return out
