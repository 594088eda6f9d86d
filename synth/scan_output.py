"""What a simulated scan hands out: colours, normals, the range mesh, and the PLY file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.image_sampling import sample_bilinear, texture_pixels
from headmodel.formats import ply
from headmodel.formats.meshdata import MeshData

__all__ = ["sample_colors", "range_mesh", "estimate_normals", "write_scan"]


def sample_colors(source, F, tri, bary) -> np.ndarray | None:
    """(N, 3) float64 colours in [0, 1] at hits (tri (N,), bary (N, 3)), or None.

    source: None, ('vertex', (M, 3)) or ('texture', uv (K, 2), uv_faces (T, 3), image (H, W, 3)
    float in [0, 1]); textures are sampled bilinearly at the hit's UV, v pointing up.
    """
    if source is None:
        return None
    if source[0] == "vertex":
        return np.einsum("ik,ikj->ij", bary, source[1][F[tri]])
    _, uv, uv_faces, image = source
    st = np.einsum("ik,ikj->ij", bary, uv[uv_faces[tri]])
    return np.clip(sample_bilinear(image, *texture_pixels(st, image.shape)), 0.0, 1.0)


def range_mesh(ray, depth, spacing, grid_shape, wrap: bool, ratio: float, P, d) -> np.ndarray:
    """Triangulate the sensor grid: (K, 3) int64 triangles into the N measured points.

    ray (N,) flat grid index of each point; depth (N,) mm along its ray; spacing (N,) mm between
    neighbouring rays there; grid_shape (rows, cols); wrap joins the last column to the first
    (a full turn); P (N, 3) the points and d (N, 3) their ray directions (for the winding).
    Each grid cell gives two triangles; one is dropped if a corner is missing or its depths
    span more than ``ratio`` grid spacings (a depth discontinuity, not a surface).
    """
    rows, cols = grid_shape
    lut = np.full(rows * cols, -1, dtype=np.int64)
    lut[ray] = np.arange(len(ray))
    ncell = cols if wrap else cols - 1
    r, c = np.divmod(np.arange((rows - 1) * ncell), ncell)
    c1 = (c + 1) % cols
    a, b = lut[r * cols + c], lut[r * cols + c1]
    e, f = lut[(r + 1) * cols + c], lut[(r + 1) * cols + c1]
    tris = np.concatenate([np.stack([a, e, b], 1), np.stack([b, e, f], 1)])
    tris = tris[(tris >= 0).all(axis=1)]
    z = depth[tris]
    tris = tris[z.max(axis=1) - z.min(axis=1) <= ratio * spacing[tris].max(axis=1)]
    n = np.cross(P[tris[:, 1]] - P[tris[:, 0]], P[tris[:, 2]] - P[tris[:, 0]])
    away = np.einsum("ij,ij->i", n, d[tris[:, 0]]) > 0
    tris[away] = tris[away][:, [0, 2, 1]]
    return tris


def estimate_normals(P, faces, d, knn: int) -> np.ndarray:
    """(N, 3) unit normals of points P (N, 3), facing their sensor (d (N, 3) ray directions).

    With range-mesh faces (K, 3): the mesh's area-weighted vertex normals, and -d for points
    no triangle uses; without: open3d's k-nearest-neighbour PCA normals.
    """
    if faces is not None:
        from headmodel.geometry import vertex_normals

        n = vertex_normals(P, faces) if len(faces) else np.zeros_like(P)
        lone = ~np.any(n != 0, axis=1)
        n[lone] = -d[lone]
    else:
        import open3d as o3d

        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=knn))
        n = np.asarray(pcd.normals).copy() if len(P) else np.zeros((0, 3))
    flip = np.einsum("ij,ij->i", n, d) > 0
    n[flip] *= -1.0
    return n


def write_scan(result, path, *, binary: bool = True) -> None:
    """Write a :class:`~synth.scanner.ScanResult` as PLY (atomically): points in the
    scan's unit (double), with colours, normals and range-mesh faces where the result has them."""

    ply.write(Path(path), MeshData(result.points, faces=result.faces, colors=result.colors,
                                   normals=result.normals), binary=binary)
