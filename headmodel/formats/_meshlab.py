"""Reading STL through pymeshlab, whose importer says what is wrong with a bad file.

Only STL goes through a library: while fuzzing, open3d and pymeshlab both crashed the
process (segmentation fault, buffer-overflow abort) on corrupt PLY and OFF files, so those
have readers of our own; on STL both survived, and MeshLab also merges STL's repeated
corners into shared vertices.  The caller checks the layout first; this module compares
what was read with what was announced.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.formats.meshdata import MeshData

__all__ = ["load"]


def _reason(e: Exception) -> str:
    text = str(e)
    if "Error details:" in text:
        text = text.split("Error details:", 1)[1]
    return " ".join(text.split()) or type(e).__name__


def load(path: Path, what: str, n_points: int | None = None, n_faces: int | None = None, *,
         normals: bool = False, point_cloud: bool = False) -> MeshData:
    """The mesh (or point cloud) in ``path``, polygons fan-triangulated by MeshLab.

    n_points, n_faces : what the header announced (None: unknown); fewer is an InputError
    normals           : keep per-vertex normals (only when the file has them; MeshLab always has some)
    """
    import pymeshlab

    ms = pymeshlab.MeshSet()
    try:
        ms.load_new_mesh(str(path))
    except Exception as e:  # pymeshlab raises its own PyMeshLabException, not a subclass of anything useful
        raise InputError(f"MeshLab cannot read the {what} file: {_reason(e)}", path=path) from None
    m = ms.current_mesh()
    n, nf = m.vertex_number(), m.face_number()
    if n == 0 or (n_points is not None and n != n_points) or (n_faces is not None and nf < n_faces) or \
            (not point_cloud and nf == 0):
        want = f" (the header announces {n_points} points and {n_faces} faces)" if n_points is not None else ""
        raise InputError(f"read {n} points and {nf} triangles{want}: the {what} file is malformed or truncated",
                         path=path)
    faces = None if point_cloud and nf == 0 else np.asarray(m.face_matrix(), dtype=np.int64)
    tex_points = tex_faces = None
    if faces is not None and m.has_wedge_tex_coord():
        tex_points = np.asarray(m.wedge_tex_coord_matrix(), dtype=np.float64)
        tex_faces = np.arange(len(tex_points), dtype=np.int64).reshape(-1, 3)
    elif faces is not None and m.has_vertex_tex_coord():
        tex_points, tex_faces = np.asarray(m.vertex_tex_coord_matrix(), dtype=np.float64), faces
    return MeshData(np.asarray(m.vertex_matrix(), dtype=np.float64), faces,
                    colors=np.asarray(m.vertex_color_matrix())[:, :3] if m.has_vertex_color() else None,
                    normals=np.asarray(m.vertex_normal_matrix(), dtype=np.float64) if normals else None,
                    tex_points=tex_points, tex_faces=tex_faces)
