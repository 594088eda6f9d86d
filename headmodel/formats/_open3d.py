"""Reading scans through open3d without its silent failures.

open3d returns an empty geometry (and prints a warning) for a missing, garbled or
truncated file; the format modules check the header themselves first, and this module
compares what open3d returns with what the header promised.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.formats.meshdata import MeshData

__all__ = ["read_bytes", "o3d_mesh", "o3d_point_cloud"]


def read_bytes(path: Path, what: str) -> bytes:
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read the {what} file: {e.strerror or e}", path=path) from None
    if not data:
        raise InputError(f"empty {what} file", path=path)
    return data


def _quiet():
    import open3d as o3d

    return o3d, o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error)


def o3d_mesh(path: Path, what: str, n_points: int | None, *, merge: bool = False, normals: bool = True) -> MeshData:
    """A triangle mesh read by open3d; InputError if it read nothing or not ``n_points`` points."""
    o3d, quiet = _quiet()
    with quiet:
        m = o3d.io.read_triangle_mesh(str(path))
        if merge:  # STL repeats every corner; a scan needs shared vertices
            m.remove_duplicated_vertices()
    n = len(m.vertices)
    if n == 0 or len(m.triangles) == 0 or (n_points is not None and n != n_points):
        got = f"{n} points and {len(m.triangles)} triangles"
        want = f" of the {n_points} the header announces" if n_points is not None else ""
        raise InputError(f"open3d read only {got}{want}: the {what} file is malformed or truncated", path=path)
    F = np.asarray(m.triangles, dtype=np.int64)
    tex_points = tex_faces = None
    if m.has_triangle_uvs():
        tex_points = np.asarray(m.triangle_uvs, dtype=np.float64)
        tex_faces = np.arange(len(tex_points), dtype=np.int64).reshape(-1, 3)
    return MeshData(np.asarray(m.vertices, dtype=np.float64), F,
                    colors=np.asarray(m.vertex_colors) if m.has_vertex_colors() else None,
                    normals=np.asarray(m.vertex_normals) if normals and m.has_vertex_normals() else None,
                    tex_points=tex_points, tex_faces=tex_faces)


def o3d_point_cloud(path: Path, what: str, n_points: int) -> MeshData:
    """A point cloud read by open3d; InputError unless it read ``n_points`` points."""
    o3d, quiet = _quiet()
    with quiet:
        p = o3d.io.read_point_cloud(str(path))
    if len(p.points) != n_points or n_points == 0:
        raise InputError(f"open3d read {len(p.points)} of the {n_points} points the header announces: "
                         f"the {what} file is malformed or truncated", path=path)
    return MeshData(np.asarray(p.points, dtype=np.float64),
                    colors=np.asarray(p.colors) if p.has_colors() else None,
                    normals=np.asarray(p.normals) if p.has_normals() else None)
