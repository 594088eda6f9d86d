"""Point-to-surface distances on triangle meshes, and the statistics reported about them.

The closest triangle comes from open3d's ``RaycastingScene.compute_closest_points`` (an
Embree BVH, float32); the closest point on that triangle is then recomputed in float64, so
distances and barycentrics are exact for the triangle found (libigl's
``point_mesh_squared_distance`` is the fallback when open3d is missing).  Coordinates are
centred on the mesh before the float32 conversion, so scans far from the origin keep their
precision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.geometry import boundary_edges
from headmodel.geometry import face_normals, vertex_normals

__all__ = ["SLIVER_SIN2", "point_to_surface", "signed_point_to_surface", "distance_stats",
           "normal_deviation_deg", "closest_on_triangles", "on_boundary", "SurfacePoints", "attach_points"]


@dataclass(frozen=True)
class SurfacePoints:
    """Points fixed to a mesh: each on triangle ``tri`` (K,) at barycentric ``bary`` (K, 3), so
    they move with the mesh (a scan's texture or marks attached to a fitted neutral)."""

    tri: np.ndarray
    bary: np.ndarray

    def carried(self, Y: np.ndarray, F: np.ndarray) -> np.ndarray:
        """(K, d) the mesh's per-vertex values Y (n, d) (positions, normals) at the points."""
        return np.einsum("sk,skd->sd", self.bary, Y[F[self.tri]])


def attach_points(points: np.ndarray, V: np.ndarray, F: np.ndarray, max_mm: float):
    """(SurfacePoints, keep (S,) bool): the points (S, 3) within ``max_mm`` of mesh V (n, 3),
    F (m, 3), fixed at their closest points."""
    P = np.asarray(points, np.float64)
    if len(P) == 0:
        return SurfacePoints(np.zeros(0, np.int64), np.zeros((0, 3))), np.zeros(0, bool)
    d, _, tri, bary = point_to_surface(P, V, F)
    keep = d <= max_mm
    return SurfacePoints(tri[keep], bary[keep]), keep


def _check(P, V, F) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    P = np.ascontiguousarray(P, dtype=np.float64)
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got shape {P.shape}")
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise ValueError(f"vertices must be (M, 3) with M > 0, got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise ValueError(f"triangles must be (T, 3) with T > 0, got shape {F.shape}")
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"triangle indices must lie in [0, {len(V)})")
    return P, V, F


def point_to_surface(P, V, F) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Unsigned distance from points to a triangle mesh, with the closest points.

    P : (N, 3) float64 query points;  V : (M, 3) float64;  F : (T, 3) int64 triangles
    returns dist (N,) float64, closest (N, 3) float64, tri (N,) int64 index into F,
            bary (N, 3) float64 with closest = sum_k bary[:, k] * V[F[tri, k]]
    """
    P, V, F = _check(P, V, F)
    if len(P) == 0:
        return np.zeros(0), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 3))
    tri = _closest_triangles(P, V, F)
    closest, bary = closest_on_triangles(P, V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]])
    return np.linalg.norm(P - closest, axis=1), closest, tri, bary


def signed_point_to_surface(P, V, F) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """As :func:`point_to_surface`, with distances positive on the side the normals face.

    The sign uses the closest triangle's normal when the closest point is inside it, and the
    barycentric blend of area-weighted vertex normals when it lies on an edge or a corner
    (where the face normal alone can give the wrong side).  Works on open meshes, unlike a
    parity test.  Returns sdist (N,), closest (N, 3), tri (N,) int64, bary (N, 3).
    """

    dist, closest, tri, bary = point_to_surface(P, V, F)
    P = np.asarray(P, dtype=np.float64)
    n = face_normals(V, F)[tri]
    on_border = (bary < 1e-9).any(axis=1)
    if on_border.any():
        n[on_border] = _interpolated_normals(V, F, tri[on_border], bary[on_border])
    side = np.einsum("ij,ij->i", P - closest, n)
    return np.where(side < 0, -dist, dist), closest, tri, bary


def distance_stats(d) -> dict[str, float]:
    """Summary of distance magnitudes: d (N,) -> {median, mean, p95, max, rms}.

    Values are in the unit of ``d``; an empty ``d`` gives NaN for every key.
    """
    d = np.abs(np.asarray(d, dtype=np.float64).reshape(-1))
    if len(d) == 0:
        return {k: float("nan") for k in ("median", "mean", "p95", "max", "rms")}
    return {"median": float(np.median(d)), "mean": float(d.mean()),
            "p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "rms": float(np.sqrt(np.mean(d * d)))}


def on_boundary(F, tri, bary) -> np.ndarray:
    """(N,) bool: the closest points of :func:`point_to_surface` (triangles tri (N,), barycentrics
    bary (N, 3) into F (T, 3)) that lie on the mesh's boundary (an edge of one triangle only).

    A point whose closest surface point is on the boundary lies beyond what the mesh covers (a
    scan's neck below a model's cut, its shoulders, hair): its distance measures the mesh's
    extent, not how well it fits."""
    F = np.asarray(F, dtype=np.int64)
    tri, bary = np.asarray(tri, dtype=np.int64), np.asarray(bary, dtype=np.float64)
    n = int(F.max()) + 1 if len(F) else 0
    rim = boundary_edges(F)
    rim_keys = rim[:, 0] * n + rim[:, 1]
    rim_vertex = np.zeros(n, bool)
    rim_vertex[rim.ravel()] = True
    zero = bary <= 1e-12
    nz = zero.sum(axis=1)
    out = np.zeros(len(tri), bool)
    # on an edge: the one opposite the zero weight
    e = np.flatnonzero(nz == 1)
    if len(e):
        k = np.argmax(zero[e], axis=1)
        a, b = F[tri[e], (k + 1) % 3], F[tri[e], (k + 2) % 3]
        out[e] = np.isin(np.minimum(a, b) * n + np.maximum(a, b), rim_keys)
    # at a corner: the vertex of the one weight left
    c = np.flatnonzero(nz >= 2)
    if len(c):
        out[c] = rim_vertex[F[tri[c], np.argmax(bary[c], axis=1)]]
    return out


def normal_deviation_deg(P, normals, V, F, *, tri=None, bary=None, oriented: bool = False) -> np.ndarray:
    """Angle between given normals and the mesh normal at the points' closest surface points.

    P : (N, 3) points;  normals : (N, 3) their normals (need not be unit);  V (M, 3), F (T, 3).
    tri (N,) / bary (N, 3): closest triangles and barycentrics if already known (from
    :func:`point_to_surface`), else computed.  The mesh normal is the barycentric blend of its
    area-weighted vertex normals.  Returns (N,) degrees: in [0, 90] ignoring orientation
    (``arccos |n1 . n2|``), or in [0, 180] when ``oriented``.
    """
    normals = np.asarray(normals, dtype=np.float64)
    if tri is None or bary is None:
        _, _, tri, bary = point_to_surface(P, V, F)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    m = _interpolated_normals(V, F, np.asarray(tri, dtype=np.int64), np.asarray(bary, dtype=np.float64))
    ln = np.linalg.norm(normals, axis=1)
    c = np.einsum("ij,ij->i", normals, m) / np.where(ln > 0, ln, 1.0)
    if not oriented:
        c = np.abs(c)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _interpolated_normals(V, F, tri, bary) -> np.ndarray:
    vn = vertex_normals(V, F)
    n = np.einsum("ik,ikj->ij", bary, vn[F[tri]])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def _closest_triangles(P, V, F) -> np.ndarray:
    """(N,) int64 index of the closest triangle to each point (float32 BVH query)."""
    try:
        import open3d as o3d
    except ImportError:  # pragma: no cover - open3d is a dependency; igl is the stated fallback
        import igl

        _, tri, _ = igl.point_mesh_squared_distance(P, V, F)
        return np.asarray(tri, dtype=np.int64).reshape(-1)
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor((V - centre).astype(np.float32)),
                        o3d.core.Tensor(F.astype(np.uint32)))
    ans = scene.compute_closest_points(o3d.core.Tensor((P - centre).astype(np.float32)))
    return ans["primitive_ids"].numpy().astype(np.int64)


SLIVER_SIN2 = 1e-10
"""A triangle whose two edges from A meet at an angle whose sine squared is under this is a
sliver for :func:`closest_on_triangles` (float64 keeps ~16 digits; the region test's
determinants lose as many as this ratio has)."""


def closest_on_triangles(P, A, B, C) -> tuple[np.ndarray, np.ndarray]:
    """Closest point on triangle (A[i], B[i], C[i]) to P[i], for every i.

    P, A, B, C : (N, 3) float64.  Returns closest (N, 3) and bary (N, 3) (weights of A, B, C).
    Voronoi-region test of Ericson, Real-Time Collision Detection §5.1.5, vectorized.
    """
    ab, ac = B - A, C - A
    ap, bp, cp = P - A, P - B, P - C
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        v_ab = _safe_div(d1, d1 - d3)
        w_ac = _safe_div(d2, d2 - d6)
        w_bc = _safe_div(d4 - d3, (d4 - d3) + (d5 - d6))
        denom = va + vb + vc
        v_in, w_in = _safe_div(vb, denom), _safe_div(vc, denom)
    zero, one = np.zeros_like(d1), np.ones_like(d1)
    conditions = [
        (d1 <= 0) & (d2 <= 0),                                  # vertex A
        (d3 >= 0) & (d4 <= d3),                                 # vertex B
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),                      # edge AB
        (d6 >= 0) & (d5 <= d6),                                 # vertex C
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),                      # edge AC
        (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),            # edge BC
    ]
    v = np.select(conditions, [zero, one, v_ab, zero, zero, 1 - w_bc], v_in)
    w = np.select(conditions, [zero, zero, zero, one, w_ac, w_bc], w_in)
    bary = np.stack([1.0 - v - w, v, w], axis=1)
    # on slivers the region test loses its digits (its determinants cancel to sin^2 of the
    # sliver's angle: a triangle 1e-6 mm high and 20 mm long put the closest point 4e-4 mm
    # off) or divides by zero: their edges, which lie on the triangle, are tried too and the
    # nearer kept
    cr = np.cross(ab, ac)
    thin = _dot(cr, cr) <= SLIVER_SIN2 * np.maximum(_dot(ab, ab) * _dot(ac, ac), 1e-300)
    if thin.any():
        a, e1, e2, p = A[thin], ab[thin], ac[thin], P[thin]

        def off(b: np.ndarray) -> np.ndarray:
            return np.linalg.norm(a + b[:, 1:2] * e1 + b[:, 2:3] * e2 - p, axis=1)

        edge, region = _closest_on_edges(p, a, B[thin], C[thin]), bary[thin]
        d_region = np.where(np.isfinite(region).all(axis=1), off(np.nan_to_num(region)), np.inf)
        bary[thin] = np.where((off(edge) <= d_region)[:, None], edge, region)
        v, w = bary[:, 1], bary[:, 2]
    return A + v[:, None] * ab + w[:, None] * ac, bary


def _closest_on_edges(P, A, B, C) -> np.ndarray:
    """(N, 3) barycentrics of the closest point on the three edges of each triangle."""
    best = np.full(len(P), np.inf)
    bary = np.zeros((len(P), 3))
    for i, j in ((0, 1), (1, 2), (2, 0)):
        U, W = (A, B, C)[i], (A, B, C)[j]
        e = W - U
        ee = _dot(e, e)
        t = np.clip(_safe_div(_dot(P - U, e), ee), 0.0, 1.0)
        d = np.linalg.norm(U + t[:, None] * e - P, axis=1)
        better = d < best
        best = np.where(better, d, best)
        b = np.zeros((len(P), 3))
        b[:, i], b[:, j] = 1.0 - t, t
        bary[better] = b[better]
    return bary


def _dot(a, b) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _safe_div(a, b) -> np.ndarray:
    # degenerate triangles make these 0/0; any point of the sliver is then as good as another
    return np.divide(a, b, out=np.zeros_like(a), where=np.abs(b) > 1e-300)
