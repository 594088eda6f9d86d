"""Vertex regions of the Face (boolean masks) and the hairline that bounds the scalp.

interior : hidden surfaces inside the contact loop (the mouth bag) and the lid margins
           (the eye sockets); never part of a metric region.
ears     : the side of each ear's base loop holding the ear (loop included).
scalp    : above the hairline, a curve y = h(theta) around the head: theta is the azimuth
           about the vertical axis through the ears' centre (0 at the front, 90 deg at the
           ear); the knots are facial-thirds anthropometry: hairline (trichion) one
           glabella-subnasale distance above the glabella, receding at the temples, passing
           above the ear and down to the nape below the ear lobes.  Ears excluded.
neck     : below the jaw plane through 2.1 (menton) and the jaw angles 2.13/2.14.
lips     : from the contact loop out to the vermilion loop; eyelids: 8 edge rings around
           each lid margin; nose: core of MakeHuman's nose-scale targets (> 50 % motion).
face     : the metric region: not scalp, neck, ears or interior, in front of the ears.
rigid    : forehead (face above the brows), nose bridge (nose above 9.12) and ears.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .head_cut import enclosed_vertices
from .topology import face_edges

__all__ = ["ring_distance", "interior_mask", "hairline_height", "height_over_hairline", "nose_mask"]


def ring_distance(n: int, faces: np.ndarray, seeds) -> np.ndarray:
    """(n,) float edge-ring count from the seed vertices (inf where unreachable)."""
    e = face_edges(faces)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    return sp.csgraph.dijkstra(g, directed=False, unweighted=True, indices=np.asarray(seeds),
                               min_only=True)


def interior_mask(n: int, faces: np.ndarray, loops: list[list[int]], outside_vertex: int) -> np.ndarray:
    """(n,) bool: vertices strictly inside any of the closed loops (the side without outside_vertex)."""
    m = np.zeros(n, dtype=bool)
    for loop in loops:
        inner = np.setdiff1d(enclosed_vertices(faces, loop, outside_vertex), loop)
        m[inner] = True
    return m


# hairline knots: azimuth (deg) -> which height rule (see hairline_height)
_KNOTS_DEG = np.array([0.0, 35.0, 60.0, 80.0, 100.0, 125.0, 180.0])


def hairline_height(theta_deg: np.ndarray, y_trichion: float, y_ear_top: float,
                    y_lobe: float) -> np.ndarray:
    """(k,) hairline height for azimuths (k,) in degrees (0 front, 90 at the ear)."""
    ys = np.array([y_trichion, y_trichion - 5.0, y_trichion - 25.0, y_ear_top + 3.0,
                   y_ear_top + 8.0, y_lobe + 5.0, y_lobe - 15.0])
    return np.interp(np.abs(theta_deg), _KNOTS_DEG, ys)


def height_over_hairline(points: np.ndarray, centre_z: float, y_trichion: float,
                         y_ear_top: float, y_lobe: float) -> np.ndarray:
    """(V,) mm each vertex lies above (> 0) or below the hairline."""
    theta = np.degrees(np.arctan2(np.abs(points[:, 0]), points[:, 2] - centre_z))
    return points[:, 1] - hairline_height(theta, y_trichion, y_ear_top, y_lobe)


def nose_mask(n: int, base_index: np.ndarray, targets: list[tuple[np.ndarray, np.ndarray]],
              frac: float = 0.5) -> np.ndarray:
    """(n,) bool Face vertices moved by more than ``frac`` of the maximum by any nose target."""
    m = np.zeros(n, dtype=bool)
    for idx, d in targets:
        mag = np.linalg.norm(d, axis=1)
        core = idx[mag > frac * mag.max()]
        pos = np.searchsorted(base_index, core)
        ok = (pos < n) & (base_index[np.minimum(pos, n - 1)] == core)
        m[pos[ok]] = True
    return m
