"""Points on the surface of a coarse scan mesh, where its vertices alone are too sparse.

Retopologised and remeshed scans (Lee Perry-Smith: 8,844 vertices for head and shoulders,
edges ~5 mm; Demosthenes: 8,394) carry their shape in the triangles, not the vertices: the
profile's 1 mm bins, the mirror-ICP's 2 mm test and the coverage check all read a cloud of
vertices 5 mm apart as holes.  ``densify_mesh`` adds area-uniform samples on the triangles
until the points are about ``spacing_mm`` apart, with the triangles' normals (signed like
their corners') and colours interpolated; a mesh dense enough already is returned as is.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from headmodel.geometry import boundary_edges
from headmodel.geometry import face_normals, triangle_areas, vertex_normals

__all__ = ["densify_mesh", "median_edge_length"]

MAX_SAMPLES = 400_000


def median_edge_length(P: np.ndarray, F: np.ndarray) -> float:
    """Median length of the triangles' (F, 3) edges over points P (N, 3)."""
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return float(np.median(np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)))


def densify_mesh(scan, spacing_mm: float = 1.5, *, seed: int = 0):
    """A ScanCloud with area-uniform surface samples added when the mesh's median edge is
    over twice ``spacing_mm``; samples have faces=None semantics (the result is a point
    cloud: ``faces`` None, ``boundary`` from the mesh's border edges for the vertices, False
    for the samples).  Scans without triangles come back unchanged."""
    F = scan.faces
    if F is None or len(F) == 0:
        return scan
    P = scan.points
    if median_edge_length(P, F) <= 2.0 * spacing_mm:
        return scan

    area = triangle_areas(P, F)
    n = int(min(MAX_SAMPLES, area.sum() / (0.8 * spacing_mm) ** 2))
    rng = np.random.default_rng(seed)
    tri = rng.choice(len(F), n, p=area / area.sum())
    u, w = rng.random((2, n))
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    bary = np.stack([1 - u - w, u, w], axis=1)
    corners = F[tri]
    S = np.einsum("nk,nkd->nd", bary, P[corners])
    Nv = scan.normals if scan.normals is not None and len(scan.normals) == len(P) else vertex_normals(P, F)
    Nf = face_normals(P, F)[tri]
    sign = np.sign(np.einsum("nd,nd->n", Nf, Nv[corners].sum(axis=1)))
    Ns = Nf * np.where(sign == 0, 1.0, sign)[:, None]
    C = None
    if scan.colors is not None:
        C = np.vstack([scan.colors, np.einsum("nk,nkd->nd", bary, scan.colors[corners])])
    edge = _border_vertices(F, len(P))
    return replace(scan, points=np.vstack([P, S]), normals=np.vstack([Nv, Ns]), colors=C, faces=None,
                   boundary=np.r_[edge, np.zeros(n, bool)])


def _border_vertices(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: vertices on an edge used by one triangle."""
    out = np.zeros(n, bool)
    out[boundary_edges(F).ravel()] = True
    return out
