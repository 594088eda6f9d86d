"""STL (stereolithography): triangle soups from scanners and CAD, ASCII or binary.

Reading goes through pymeshlab, after checking that the file is one of the two STL layouts;
MeshLab merges corners at the same position into shared vertices (a scan needs a connected
mesh, STL stores every corner separately).  Facet normals are not per-vertex, so they are
dropped.  Writing is our own binary STL: float32 coordinates, as the format demands.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_bytes
from headmodel.errors import InputError
from headmodel.formats._files import read_bytes
from headmodel.formats._meshlab import load
from headmodel.formats.meshdata import MeshData, as_mesh
from headmodel.geometry import face_normals

__all__ = ["read", "read_mesh", "write"]

_RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


def _check(data: bytes, path: Path) -> None:
    if len(data) >= 84:
        n = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if len(data) == 84 + 50 * n:
            if n == 0:
                raise InputError("binary STL file holds no triangles", path=path)
            return
    if not data.lstrip()[:5].lower() == b"solid":
        raise InputError("not an STL file: neither 'solid ...' text nor a binary STL whose size matches "
                         "its triangle count (84 + 50 bytes per triangle)", path=path)


def read(path) -> MeshData:
    """points (N, 3) float64 (merged corners), faces (F, 3) int64; no colours or normals."""
    path = Path(path)
    _check(read_bytes(path, "STL"), path)
    return load(path, "STL")


read_mesh = read


def write(path, data) -> None:
    """Write a mesh (MeshData, Scene, IndexedFaceSet or (V, F)) as binary STL, atomically."""
    mesh = as_mesh(data)
    if mesh.faces is None:
        raise ValueError("STL stores triangles only; a point cloud cannot be written as STL")
    rec = np.zeros(mesh.n_faces, dtype=_RECORD)
    rec["corners"] = mesh.points[mesh.faces]
    rec["normal"] = face_normals(mesh.points, mesh.faces)
    header = b"binary STL written by headforge".ljust(80, b" ")
    atomic_write_bytes(path, header + np.uint32(mesh.n_faces).tobytes() + rec.tobytes())
