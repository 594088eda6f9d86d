"""A neutral range scan as the fitter wants it: millimetres, cleaned, with normals and borders.

``load_scan`` reads any mesh or point cloud (through ``headmodel.formats.read_mesh`` when it
exists, open3d otherwise), converts the declared unit to mm and refuses a head whose size
is implausible for that unit.  ``clean_scan`` removes duplicate points, small floating
components and outliers and estimates missing normals.  ``working_cloud`` voxel-averages
the scan to the fitter's working density and marks the scan's border points (hole rims and
the outer rim), the points non-rigid ICP must not pull toward.  ``face_coverage`` says how
much of the face the scan sees.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.geometry import boundary_edges

__all__ = ["ScanCloud", "UNITS_MM", "HEAD_SIZE_MM", "load_scan", "check_head_size",
           "clean_scan", "working_cloud", "boundary_points", "face_coverage", "cell_ids", "median_spacing"]

UNITS_MM = {"mm": 1.0, "cm": 10.0, "dm": 100.0, "m": 1000.0, "in": 25.4}
# largest extent of a head scan, from a face-only capture to a head with neck and shoulders
HEAD_SIZE_MM = (80.0, 800.0)
_TYPICAL_HEAD_MM = 250.0


@dataclass
class ScanCloud:
    """A scan in millimetres.

    points   : (N, 3) float64 mm
    normals  : (N, 3) float64 unit, outward, or None
    colors   : (N, 3) float64 in [0, 1], or None
    faces    : (F, 3) int64 triangles into points, or None for a point cloud
    boundary : (N,) bool, True on the scan's border (hole rims, outer rim), or None
    unit_mm  : mm per unit of the file (the declared unit), for scan_to_model
    units    : the declared unit, or "auto" (points as in the file, unit_mm 1, until
               fitting.scan.frame finds the unit from the head's size)
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    faces: np.ndarray | None = None
    boundary: np.ndarray | None = None
    unit_mm: float = 1.0
    units: str = "mm"

    def __len__(self) -> int:
        return len(self.points)


def load_scan(path: str | Path, units: str = "mm") -> ScanCloud:
    """Read a scan file and convert it to mm; InputError for unreadable files or wrong units.

    returns a ScanCloud with points (N, 3) mm and whatever normals, colours and triangles
    the file has (quads and polygons are triangulated).
    """
    path = Path(path)
    if units not in UNITS_MM and units != "auto":
        raise InputError(f"unknown unit {units!r} (expected one of {', '.join(UNITS_MM)})", path=path)
    if not path.is_file():
        raise InputError("scan file not found", path=path)
    P, F, N, C = _read_raw(path)
    if len(P) < 100:
        raise InputError(f"scan has only {len(P)} points; a head scan needs thousands", path=path)
    if not np.all(np.isfinite(P)):
        keep = np.all(np.isfinite(P), axis=1)
        P, N, C, F = _subset(P, N, C, F, keep)
    if units == "auto":  # the unit comes from the head's size (fitting.scan.units)
        return ScanCloud(P, N, C, F, None, 1.0, "auto")
    k = UNITS_MM[units]
    check_head_size(P * k, units, path=path)
    return ScanCloud(P * k, N, C, F, None, k, units)


def check_head_size(points_mm: np.ndarray, units: str, *, path=None) -> float:
    """Refuse a scan whose largest extent is no plausible head size; returns that extent (mm).

    points_mm : (N, 3) float64, already converted with the declared ``units``.
    The message names the unit that would make the head plausible ("is the unit m?").
    """
    P = np.asarray(points_mm, dtype=np.float64)
    lo, hi = np.percentile(P, [0.5, 99.5], axis=0)
    size = float(np.max(hi - lo))
    if HEAD_SIZE_MM[0] <= size <= HEAD_SIZE_MM[1]:
        return size
    raw = size / UNITS_MM[units]
    fits = {u: raw * k for u, k in UNITS_MM.items() if HEAD_SIZE_MM[0] <= raw * k <= HEAD_SIZE_MM[1]}
    if fits:
        likely = min(fits, key=lambda u: abs(np.log(fits[u] / _TYPICAL_HEAD_MM)))
        hint = f": is the unit {likely}?"
    else:
        hint = ": no unit makes it head-sized; is it a head scan?"
    raise InputError(f"scan is {size:.3g} mm tall (declared unit {units}; a head scan is "
                     f"{HEAD_SIZE_MM[0]:.0f}-{HEAD_SIZE_MM[1]:.0f} mm){hint}", path=path)


def _read_raw(path: Path):
    """-> points (N, 3), triangles (F, 3) or None, normals or None, colours (N, 3) in [0, 1] or None."""
    got = _read_with_headmodel(path)
    return got if got is not None else _read_with_open3d(path)


def _read_with_headmodel(path: Path):
    try:
        from headmodel.formats import read_mesh  # PLY, OBJ, STL, OFF, VRML
    except ImportError:
        return None
    try:
        m = read_mesh(path)
    except InputError:
        raise
    except (ValueError, OSError) as e:  # a reader's complaint, said as the one user error
        raise InputError(f"cannot read the scan: {e}", path=path) from None
    P = np.asarray(getattr(m, "points", getattr(m, "vertices", None)), dtype=np.float64)
    tri = m.triangles() if callable(getattr(m, "triangles", None)) else getattr(m, "faces", None)
    F = None if tri is None or len(tri) == 0 else np.asarray(tri, dtype=np.int64)
    N = getattr(m, "normals", None)
    C = getattr(m, "colors", None)
    return (P, F, None if N is None else np.asarray(N, np.float64),
            None if C is None else np.asarray(C, np.float64))


def _read_with_open3d(path: Path):
    import open3d as o3d

    suffix = path.suffix.lower()
    if suffix not in (".ply", ".obj", ".stl", ".off", ".pcd", ".xyz", ".pts"):
        raise InputError(f"cannot read {suffix} scans without headmodel.formats (have PLY, OBJ, "
                         "STL, OFF, PCD, XYZ)", path=path)
    F = None
    mesh = None
    if suffix in (".ply", ".obj", ".stl", ".off"):
        mesh = o3d.io.read_triangle_mesh(str(path))
        if len(mesh.triangles) > 0:
            F = np.asarray(mesh.triangles, dtype=np.int64)
    if F is not None:
        P = np.asarray(mesh.vertices, dtype=np.float64)
        N = np.asarray(mesh.vertex_normals, np.float64) if mesh.has_vertex_normals() else None
        C = np.asarray(mesh.vertex_colors, np.float64) if mesh.has_vertex_colors() else None
        return P, F, N, C
    pcd = o3d.io.read_point_cloud(str(path))
    if len(pcd.points) == 0:
        raise InputError("no points read: not a mesh or point cloud open3d understands", path=path)
    P = np.asarray(pcd.points, dtype=np.float64)
    N = np.asarray(pcd.normals, np.float64) if pcd.has_normals() else None
    C = np.asarray(pcd.colors, np.float64) if pcd.has_colors() else None
    return P, None, N, C


def cell_ids(P: np.ndarray, size: float) -> np.ndarray:
    """(N,) int64 dense index of each point's grid cell of edge ``size`` (first cell 0).

    The grid is anchored at the coordinate origin, not at the cloud's corner: otherwise scan
    that reaches further (a torso, a stand) shifts every cell, and the face's voxel averages
    with them.  Rows are sorted with lexsort (np.unique over rows is ~10x slower, and one
    scalar key per cell overflows int64 on fine grids)."""
    k = np.floor(P / size).astype(np.int64)
    order = np.lexsort((k[:, 2], k[:, 1], k[:, 0]))
    ks = k[order]
    new = np.r_[True, np.any(ks[1:] != ks[:-1], axis=1)]
    inv = np.empty(len(P), np.int64)
    inv[order] = np.cumsum(new) - 1
    return inv


def _subset(P, N, C, F, keep: np.ndarray):
    """Keep points where ``keep`` (N,) bool; triangles touching a dropped point go too."""
    new = np.cumsum(keep) - 1
    if F is not None:
        F = F[np.all(keep[F], axis=1)]
        F = new[F]
    return P[keep], None if N is None else N[keep], None if C is None else C[keep], F


def clean_scan(scan: ScanCloud, *, min_component_fraction: float = 0.05,
               outliers_and_normals: bool = True) -> ScanCloud:
    """Duplicates, floating components smaller than ``min_component_fraction`` of the largest,
    outliers; then outward normals where the file had none.  Returns a new ScanCloud.

    ``outliers_and_normals=False`` leaves the last two to :func:`working_cloud`, which does
    them on far fewer points (the fitter's way: 200k-point scans in a fraction of a second).
    """
    P, N, C, F = scan.points, scan.normals, scan.colors, scan.faces
    inv = cell_ids(P + 0.5e-4, 1e-4)
    _, first = np.unique(inv, return_index=True)
    keep = np.zeros(len(P), bool)
    keep[first] = True
    if F is not None:  # weld duplicates (STL) instead of cutting their triangles
        rep = np.zeros(inv.max() + 1, np.int64)
        rep[inv[first]] = first
        F = rep[inv.reshape(-1)][F]
        F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])]
        used = np.zeros(len(P), bool)
        used[F.reshape(-1)] = True
        keep &= used
    P, N, C, F = _subset(P, N, C, F, keep)
    keep = _mesh_components(P, F, min_component_fraction) if F is not None else \
        _cloud_components(P, min_component_fraction)
    P, N, C, F = _subset(P, N, C, F, keep)
    if outliers_and_normals:
        if F is None:
            P, N, C, F = _subset(P, N, C, F, _statistical_inliers(P))
        if N is None or len(N) != len(P):
            N = _estimate_normals(P, F)
    return replace(scan, points=P, normals=N, colors=C, faces=F, boundary=None)


def _mesh_components(P, F, frac: float) -> np.ndarray:
    """(N,) bool: points of triangle components with >= frac of the largest one's triangles."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    n = len(P)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]]])
    A = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    _, lab = connected_components(A, directed=False)
    tri_count = np.bincount(lab[F[:, 0]], minlength=lab.max() + 1)
    return tri_count[lab] >= frac * tri_count.max()


def _cloud_components(P, frac: float) -> np.ndarray:
    """(N,) bool: points of DBSCAN clusters (on a 4 mm voxel grid) with >= frac of the largest."""
    import open3d as o3d

    inv = cell_ids(P, 4.0)
    centres = np.zeros((inv.max() + 1, 3))
    np.add.at(centres, inv, P)
    centres /= np.bincount(inv)[:, None]
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
    lab = np.asarray(pcd.cluster_dbscan(eps=10.0, min_points=3))
    if lab.max() < 0:
        return np.ones(len(P), bool)
    size = np.bincount(inv, minlength=len(centres))
    per = np.bincount(lab[lab >= 0], weights=size[lab >= 0])
    good = np.zeros(len(centres), bool)
    good[lab >= 0] = per[lab[lab >= 0]] >= frac * per.max()
    return good[inv]


# radius outlier removal on the working cloud: within 2.7 voxels (4 mm at 1.5) a surface
# point has ~25 neighbours, a rim point ~12, a stray return 0-3; a share of 0.25 of the
# median also dropped sparse real points (hair, the under-chin's edge: head 2's truth->fit
# p95 0.92 -> 1.05 mm), 0.1 keeps them and still drops 99 % of the strays in front of the face
_RADIUS_VOXELS, _RADIUS_SHARE = 2.7, 0.1


def _radius_inliers(P: np.ndarray, radius: float, share: float = _RADIUS_SHARE) -> np.ndarray:
    """(M,) bool: points of P (M, 3) with at least ``share`` of the median neighbour count
    within ``radius`` (and at least 1): a surface is dense, stray returns are alone or in
    small clumps off it (of a 5 % outlier rate ~1 in 10 stay, 1 in 100 in front of the face)."""
    from scipy.spatial import cKDTree

    if len(P) < 10:
        return np.ones(len(P), bool)
    cnt = cKDTree(P).query_ball_point(P, radius, return_length=True) - 1
    return cnt >= max(1.0, share * float(np.median(cnt)))


def _statistical_inliers(P) -> np.ndarray:
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    _, idx = pcd.remove_statistical_outlier(nb_neighbors=20, std_ratio=3.0)
    keep = np.zeros(len(P), bool)
    keep[np.asarray(idx, dtype=np.int64)] = True
    return keep


def _estimate_normals(P, F) -> np.ndarray:
    """(N, 3) unit normals, flipped to point away from the scan's centroid."""
    if F is not None:
        from headmodel.geometry import vertex_normals
        N = vertex_normals(P, F)
    else:
        import open3d as o3d
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
        spacing = median_spacing(P)
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=6 * spacing, max_nn=30))
        N = np.asarray(pcd.normals).copy()
    out = np.einsum("ij,ij->i", N, P - P.mean(axis=0)) < 0
    if F is not None:  # a mesh's winding is coherent: flip it as a whole, by majority
        return -N if out.mean() > 0.5 else N
    N[out] *= -1
    return N


def median_spacing(P: np.ndarray, sample: int = 2000) -> float:
    """Median nearest-neighbour distance (mm) from a sample of ``sample`` points of P (S, 3)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    idx = rng.choice(len(P), min(sample, len(P)), replace=False)
    d, _ = cKDTree(P).query(P[idx], k=2)
    return float(np.median(d[:, 1]))


def working_cloud(scan: ScanCloud, voxel_mm: float = 1.5) -> ScanCloud:
    """Voxel-averaged copy of a cleaned scan (M <= N points) with ``boundary`` (M,) set.

    Points, normals and colours are averaged per voxel; a voxel is border if any of its
    points lies on a mesh border edge, or if the averaged cloud's neighbourhood is lopsided.
    Stray returns (few neighbours within 2.7 voxels) are dropped; a point cloud without
    normals also gets a statistical outlier removal and its normals estimated here.
    """
    P, N = scan.points, scan.normals
    if N is None and scan.faces is not None:
        N = _estimate_normals(P, scan.faces)
    on_edge = _mesh_border(scan.faces, len(P)) if scan.faces is not None else None
    inv = cell_ids(P, voxel_mm)
    m = inv.max() + 1
    cnt = np.bincount(inv, minlength=m)[:, None]

    def avg(X):
        out = np.zeros((m, X.shape[1]))
        np.add.at(out, inv, X)
        return out / cnt

    Pw = avg(P)
    Cw = avg(scan.colors) if scan.colors is not None else None
    edge = np.bincount(inv, weights=on_edge, minlength=m) > 0 if on_edge is not None else None
    Nw = None
    if N is not None:
        Nw = avg(N)
        Nw /= np.maximum(np.linalg.norm(Nw, axis=1, keepdims=True), 1e-12)
    # stray returns are dropped whether or not the file had normals: one in front of the
    # face becomes the profile's "nose tip" and turns the whole fit
    keep = _radius_inliers(Pw, _RADIUS_VOXELS * voxel_mm)
    if N is None:
        keep[keep] = _statistical_inliers(Pw[keep])
    Pw, Cw, Nw, edge = (None if X is None else X[keep] for X in (Pw, Cw, Nw, edge))
    if Nw is None:
        Nw = _estimate_normals(Pw, None)
    border = boundary_points(Pw, Nw)
    if edge is not None:
        border |= edge
    return ScanCloud(Pw, Nw, Cw, None, border, scan.unit_mm)


def _mesh_border(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) float 1.0 on vertices of edges used by exactly one triangle."""
    out = np.zeros(n)
    out[boundary_edges(F).ravel()] = 1.0
    return out


def boundary_points(P: np.ndarray, N: np.ndarray, k: int = 16, ratio: float = 0.35) -> np.ndarray:
    """(M,) bool border flags of a cloud P (M, 3) with normals N (M, 3).

    A point is on the border when the centroid of its k neighbours, in its tangent plane,
    is off-centre by more than ``ratio`` of their mean distance (about 0.6 on a straight
    rim, 0.1 inside), which catches hole rims in clouds that have no connectivity.
    """
    from scipy.spatial import cKDTree

    d, idx = cKDTree(P).query(P, k=k + 1)
    off = P[idx[:, 1:]].mean(axis=1) - P
    off -= np.einsum("ij,ij->i", off, N)[:, None] * N
    return np.linalg.norm(off, axis=1) > ratio * d[:, 1:].mean(axis=1)


def face_coverage(scan: ScanCloud, face_points: np.ndarray, *, max_dist_mm: float = 4.0,
                  tree=None) -> float:
    """Fraction of face points (K, 3), in the scan's frame, with an inner scan point nearby."""
    from scipy.spatial import cKDTree

    tree = tree or cKDTree(scan.points)
    d, j = tree.query(np.asarray(face_points, dtype=np.float64), distance_upper_bound=max_dist_mm)
    ok = np.isfinite(d)
    if scan.boundary is not None:
        ok[ok] &= ~scan.boundary[j[ok]]
    return float(ok.mean()) if len(ok) else 0.0
