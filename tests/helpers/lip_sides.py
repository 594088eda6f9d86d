"""Which lip a vertex belongs to, on two meshes whose mouths are slits (the generic head and an
ICT-FaceKit identity), for carrying a motion from one to the other by closest points.

Closed lips touch: the upper lip's rim and the lower lip's lie within a millimetre of each
other, so a closest point taken across a mouth may land on the other lip, and a jaw opening
carried that way keeps the mouth shut (docs/capture_registration.md, "Where the jaw's error
is").  Geometry cannot tell the two rims apart there, but the mesh can: the lips join only at
the corners, so a vertex of the upper lip is nearer, along the surface, to the upper rim's
midpoint than to the lower rim's.

    mesh_sides(V, F, upper, lower)   -> (n,) +1 nearer the upper vertex, -1 the lower
    slit_rims(V, F, near)             -> (upper, lower) rim vertices of the mouth hole nearest ``near``
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from headmodel.generic_build.topology import boundary_loops
from headmodel.geometry import mesh_edges

__all__ = ["mesh_sides", "slit_rims"]


def mesh_sides(V: np.ndarray, F: np.ndarray, upper: int, lower: int) -> np.ndarray:
    """(n,) int: +1 where vertex i of V (n, 3), F (m, 3) is nearer ``upper`` than ``lower``
    along the mesh's edges, -1 where nearer ``lower`` (0 if neither is reachable)."""
    E = np.asarray(mesh_edges(F), dtype=np.int64)
    w = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1)
    G = sp.coo_matrix((w, (E[:, 0], E[:, 1])), shape=(len(V), len(V))).tocsr()
    d = dijkstra(G, directed=False, indices=[upper, lower])
    side = np.where(d[0] < d[1], 1, -1)
    side[~np.isfinite(np.minimum(d[0], d[1]))] = 0
    return side


def slit_rims(V: np.ndarray, F: np.ndarray, near: np.ndarray) -> tuple[int, int]:
    """(upper, lower): on the border loop of V (n, 3), F (m, 3) whose centre lies nearest the
    point ``near`` (3,) (a mouth hole), the loop's vertices nearest its centre line (the
    vertical through the loop's centre) above and below the centre; y is up."""
    loops = [np.asarray(lp) for lp in boundary_loops(F) if len(lp) >= 8]
    if not loops:
        raise ValueError("the mesh has no border loop: no mouth hole to split the lips at")
    loop = min(loops, key=lambda lp: np.linalg.norm(V[lp].mean(axis=0) - near))
    c = V[loop].mean(axis=0)
    up, dn = loop[V[loop, 1] >= c[1]], loop[V[loop, 1] < c[1]]
    if len(up) == 0 or len(dn) == 0:
        raise ValueError("the mouth hole has no upper and lower rim")
    return int(up[np.argmin(np.abs(V[up, 0] - c[0]))]), int(dn[np.argmin(np.abs(V[dn, 0] - c[0]))])
