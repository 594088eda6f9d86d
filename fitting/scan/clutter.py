"""What a scan holds besides the subject: a floor or turntable plane, a wall, floaters.

The frame search (``fitting.scan.orientation``) scores hypotheses by how much of the generic
head lands on the scan, and it thins the scan over its extent; a floor disc twice the head's
width or points a metre away spread that extent and draw the hypotheses' starts off the
head.  ``clutter_mask`` finds them before the search, in the scan's own units (the unit is
not known yet, so every length is a multiple of the scan's point spacing or extent):

- **planes**: RANSAC planes (open3d) holding a sizeable share of the points with nearly all
  the other points on one side of them: a floor, a turntable, a wall behind the subject.  A
  face or a skull has points on both sides of any plane through a tenth of it;
- **floaters**: points more than a few spacings from the large clusters (DBSCAN on a voxel
  grid) of what is left.

The fit's head cut (``fitting.scan.frame``) still decides what the fit uses; this mask only
keeps the search on the subject.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

__all__ = ["ClutterOptions", "clutter_mask"]


@dataclass(frozen=True)
class ClutterOptions:
    """Lengths in voxels of the working grid (the scan's extent / ``grid_cells``)."""

    grid_cells: int = 150            # voxels across the scan's largest extent
    plane_tolerance: float = 1.0     # RANSAC inlier distance
    min_plane_share: float = 0.05    # of the voxel points, for a plane to count
    one_side_share: float = 0.97     # of the other points on one side of it
    max_planes: int = 3
    cluster_gap: float = 3.0         # DBSCAN eps, in point spacings: points this close are one object
    min_cluster_share: float = 0.10  # of the largest cluster, for another cluster to count as subject
    near_gap: float = 10.0           # point spacings from the subject within which points stay


def clutter_mask(points: np.ndarray, *, options: ClutterOptions = ClutterOptions()) -> np.ndarray:
    """(N,) bool: True where a point of ``points`` (N, 3), any unit, is the subject rather than
    a plane under or behind it or a floater.  Every point is kept when too few remain."""
    P = np.asarray(points, np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {P.shape}")
    if len(P) < 200:
        return np.ones(len(P), bool)
    keep = _clutter_mask(P, options)
    return keep if keep.sum() >= max(100, 0.05 * len(P)) else np.ones(len(P), bool)


def _clutter_mask(P: np.ndarray, o: ClutterOptions) -> np.ndarray:
    voxel = float(np.max(np.ptp(P, axis=0))) / o.grid_cells
    if voxel <= 0:
        return np.ones(len(P), bool)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P)).voxel_down_sample(voxel)
    V = np.asarray(pcd.points)
    subject = np.ones(len(V), bool)
    o3d.utility.random.seed(0)  # RANSAC: the same scan gives the same mask
    for _ in range(o.max_planes):
        rest = np.flatnonzero(subject)
        if len(rest) < 200:
            break
        sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(V[rest]))
        (a, b, c, d), inl = sub.segment_plane(o.plane_tolerance * voxel, 3, 500)
        if len(inl) < o.min_plane_share * len(V):
            break
        side = V[rest] @ np.array([a, b, c]) + d
        out = np.ones(len(rest), bool)
        out[inl] = False
        away = side[out]
        beyond = np.abs(away) > 2.0 * o.plane_tolerance * voxel
        if beyond.sum() == 0 or max((away[beyond] > 0).mean(), (away[beyond] < 0).mean()) < o.one_side_share:
            break  # points on both sides: part of the subject, not a floor or a wall
        subject[rest[inl]] = False
    labels = np.full(len(V), -1)
    kept = np.flatnonzero(subject)
    # a sparse cloud (bare mesh vertices, a thin point cloud) is spaced wider than the grid
    spacing = max(voxel, float(np.median(cKDTree(V[kept]).query(V[kept], k=2)[0][:, 1])))
    sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(V[kept]))
    labels[kept] = np.asarray(sub.cluster_dbscan(eps=o.cluster_gap * spacing, min_points=3))
    sizes = np.bincount(labels[labels >= 0]) if (labels >= 0).any() else np.zeros(0, int)
    if len(sizes) == 0:
        return np.ones(len(P), bool)
    big = np.isin(labels, np.flatnonzero(sizes >= o.min_cluster_share * sizes.max()))
    # DBSCAN's noise and small clusters beside the subject (eyelashes, a sparse ear) stay
    near = cKDTree(V[big]).query(V)[0] <= o.near_gap * spacing
    good = subject & near
    # every loaded point follows its voxel's verdict
    return good[cKDTree(V).query(P)[1]]
