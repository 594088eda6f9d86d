"""OFF (Object File Format, Geomview): ``OFF`` / ``COFF`` text meshes.

Reading goes through open3d (polygons fan-triangulated; COFF colours kept) after checking
the header; writing is our own text (``COFF`` when the mesh has colours), exact floats.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text
from headmodel.errors import InputError
from headmodel.formats._open3d import o3d_mesh, read_bytes
from headmodel.formats._text import float_format, rows, rows_with_ints
from headmodel.formats.meshdata import MeshData, as_mesh

__all__ = ["read", "read_mesh", "write"]


def _counts(data: bytes, path: Path) -> int:
    """Check the header; the number of vertices it announces."""
    words = []
    for line in data[:4096].decode("latin-1").splitlines():
        words += line.split("#", 1)[0].split()
        if len(words) >= 4:
            break
    if not words or words[0] not in ("OFF", "COFF"):
        found = words[0] if words else ""
        raise InputError(f"not an OFF file: expected 'OFF' or 'COFF' first, found {found[:20]!r}", path=path,
                         line=1)
    try:
        nv, nf = int(words[1]), int(words[2])
    except (IndexError, ValueError):
        raise InputError("OFF header needs the vertex, face and edge counts", path=path, line=1) from None
    if nv <= 0 or nf <= 0:
        raise InputError(f"OFF file announces {nv} vertices and {nf} faces; need a mesh", path=path)
    return nv


def read(path) -> MeshData:
    """points (N, 3) float64, faces (F, 3) int64 (polygons fan-triangulated), COFF colours (N, 3)."""
    path = Path(path)
    nv = _counts(read_bytes(path, "OFF"), path)
    return o3d_mesh(path, "OFF", nv)


read_mesh = read


def write(path, data, *, digits: int | None = None) -> None:
    """Write a mesh (MeshData, Scene, IndexedFaceSet or (V, F)) as OFF/COFF text, atomically."""
    mesh = as_mesh(data)
    faces = mesh.faces if mesh.faces is not None else np.zeros((0, 3), dtype=np.int64)
    fmt = float_format(digits)
    if mesh.colors is None:
        head, verts = "OFF", rows(mesh.points, "", "\n", fmt, "points")
    else:
        rgba = np.hstack([np.clip(np.rint(mesh.colors * 255.0), 0, 255), np.full((mesh.n_points, 1), 255)])
        head, verts = "COFF", rows_with_ints(mesh.points, rgba, "\n", fmt, "points")
    text = f"{head}\n{mesh.n_points} {len(faces)} 0\n" + verts
    text += rows(np.hstack([np.full((len(faces), 1), 3), faces]), "", "\n", what="faces")
    atomic_write_text(path, text)
