"""PLY (Stanford polygon file): scans and meshes, ASCII or binary.

Reading and writing are our own, one numpy structured array per element, so both are
exact and fast, and a garbled or truncated file is an InputError naming the reason (open3d
and pymeshlab crash the process on some corrupt PLY files: see ``_ply_read``).  Polygons
are fan-triangulated on reading; a file without faces is a point cloud.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_bytes
from headmodel.errors import InputError
from headmodel.formats._files import read_bytes
from headmodel.formats._ply_read import PlyHeader, read_elements, read_header
from headmodel.formats._text import float_format, rows, rows_with_ints
from headmodel.formats.meshdata import MeshData, as_mesh, resolve_texture
from headmodel.scenegraph import triangulate

__all__ = ["read", "read_mesh", "write", "read_header", "PlyHeader"]

_COLORS = (("red", "green", "blue"), ("diffuse_red", "diffuse_green", "diffuse_blue"), ("r", "g", "b"))
_UVS = (("texture_u", "texture_v"), ("s", "t"), ("u", "v"))


def _column(cols: dict, names, what: str, path):
    missing = [n for n in names if n not in cols]
    if missing:
        raise InputError(f"PLY {what} has no property {missing[0]!r}", path=path)
    lists = [n for n in names if isinstance(cols[n], tuple)]
    if lists:
        raise InputError(f"PLY {what} property {lists[0]!r} must be a number, not a list", path=path)
    return np.stack([np.asarray(cols[n], dtype=np.float64) for n in names], axis=1)


def _first(cols: dict, choices):
    return next((names for names in choices if all(n in cols for n in names)), None)


def _vertex_colors(cols: dict, header: PlyHeader):
    names = _first(cols, _COLORS)
    if names is None or any(isinstance(cols[n], tuple) for n in names):
        return None
    rgb = np.stack([np.asarray(cols[n], dtype=np.float64) for n in names], axis=1)
    vprops = {p.name: p.type for el in header.elements if el.name == "vertex" for p in el.props}
    if vprops[names[0]][0] in "iu":  # uchar 0..255 by convention (also ushort 0..65535)
        rgb /= 65535.0 if vprops[names[0]] in ("u2", "i2") else 255.0
    return np.clip(rgb, 0.0, 1.0) if np.isfinite(rgb).all() else None


def _faces(cols: dict, n_points: int, path):
    """Polygon lists -> (F, 3) fan triangles, and per-corner uv (MeshLab's ``texcoord``) if present."""
    key = "vertex_indices" if "vertex_indices" in cols else "vertex_index" if "vertex_index" in cols else None
    if key is None or not isinstance(cols[key], tuple):
        raise InputError("PLY face element has no 'vertex_indices' list", path=path)
    sizes, index = cols[key]
    if len(sizes) and sizes.min() < 3:
        raise InputError(f"PLY face {int(np.argmin(sizes))} has {int(sizes.min())} corners; a face needs 3",
                         path=path)
    index = np.asarray(index, dtype=np.int64)
    if index.size and (index.min() < 0 or index.max() >= n_points):
        bad = int(index.max()) if index.max() >= n_points else int(index.min())
        raise InputError(f"a PLY face refers to vertex {bad}, but the file has {n_points}", path=path)
    faces = triangulate(sizes, index)
    tex = cols.get("texcoord")
    if isinstance(tex, tuple) and np.array_equal(tex[0], 2 * sizes):
        uv = np.asarray(tex[1], dtype=np.float64).reshape(-1, 2)
        return faces, uv, triangulate(sizes, np.arange(len(uv)))
    return faces, None, None


def read(path) -> MeshData:
    """The mesh or point cloud in a PLY file (ASCII or binary, either byte order).

    returns MeshData: points (N, 3); faces (F, 3) (polygons fan-triangulated) or None when
    the file has no faces; colors (N, 3) in [0, 1], normals (N, 3) and texture coordinates
    (per vertex ``texture_u``/``s``/``u``, or MeshLab's per-corner ``texcoord``) when present;
    ``texture`` from a ``comment TextureFile <name>`` line (MeshLab's convention).
    """
    path = Path(path)
    data = read_bytes(path, "PLY")
    h = read_header(data, path)
    elements = read_elements(data, h, path)
    counts = {el.name: el.count for el in h.elements}
    vert = elements.get("vertex")
    if not vert or counts["vertex"] == 0:
        raise InputError("PLY file has no vertices", path=path)
    points = _column(vert, ("x", "y", "z"), "vertex", path)
    if not np.isfinite(points).all():
        bad = ~np.isfinite(points).all(axis=1)
        kind = "NaN" if np.isnan(points[bad]).any() else "infinite"
        kind = "NaN and infinite" if kind == "NaN" and np.isinf(points[bad]).any() else kind
        raise InputError(f"PLY vertex coordinates hold {kind} values ({int(bad.sum())} of {len(points)} "
                         f"vertices, the first is vertex {int(np.argmax(bad))})", path=path)
    normals = _column(vert, ("nx", "ny", "nz"), "vertex", path) if _first(vert, [("nx", "ny", "nz")]) else None
    if normals is not None and not np.isfinite(normals).all():
        normals = None
    faces = tex_points = tex_faces = None
    face = elements.get("face")
    if face is not None and counts["face"] > 0:
        faces, tex_points, tex_faces = _faces(face, len(points), path)
        uv_names = _first(vert, _UVS)
        if tex_points is None and uv_names:
            tex_points, tex_faces = _column(vert, uv_names, "vertex", path), faces
    mesh = MeshData(points, faces, _vertex_colors(vert, h), normals, tex_points, tex_faces)
    for c in h.comments:
        if c.startswith("TextureFile "):
            mesh.texture = c[len("TextureFile "):].strip()
            resolve_texture(mesh, path)
            break
    return mesh


read_mesh = read


def _vertex_dtype(mesh: MeshData, double: bool) -> np.dtype:
    f = "<f8" if double else "<f4"
    fields = [("x", f), ("y", f), ("z", f)]
    if mesh.normals is not None:
        fields += [("nx", f), ("ny", f), ("nz", f)]
    if mesh.colors is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    return np.dtype(fields)


def _header_text(mesh: MeshData, dtype: np.dtype, fmt: str) -> str:
    names = {"<f8": "double", "<f4": "float", "|u1": "uchar"}
    lines = ["ply", f"format {fmt} 1.0", "comment written by headforge"]
    if mesh.texture:
        lines.append(f"comment TextureFile {Path(mesh.texture).name}")
    lines.append(f"element vertex {mesh.n_points}")
    lines += [f"property {names[dtype.fields[n][0].str]} {n}" for n in dtype.names]
    if mesh.faces is not None:
        lines += [f"element face {mesh.n_faces}", "property list uchar int vertex_indices"]
    return "\n".join(lines + ["end_header"]) + "\n"


def write(path, data, *, binary: bool = True, double: bool = True, digits: int | None = None) -> None:
    """Write a mesh or point cloud (MeshData, Scene, IndexedFaceSet or (V, F)) as PLY, atomically.

    binary : little-endian binary (default) or ASCII
    double : coordinates and normals as double (exact) or float
    digits : ASCII only: None writes floats exactly, an int ``%.<digits>g``
    Colours are written as uchar 0..255; a Scene is flattened to world coordinates and
    triangulated.
    """
    mesh = as_mesh(data)
    for what, a in (("points", mesh.points), ("normals", mesh.normals)):
        if a is not None and not np.isfinite(a).all():
            raise ValueError(f"{what} hold NaN or infinite values; PLY readers reject them")
    dtype = _vertex_dtype(mesh, double)
    v = np.empty(mesh.n_points, dtype=dtype)
    v["x"], v["y"], v["z"] = mesh.points.T
    if mesh.normals is not None:
        v["nx"], v["ny"], v["nz"] = mesh.normals.T
    if mesh.colors is not None:
        c = np.clip(np.rint(mesh.colors * 255.0), 0, 255).astype(np.uint8)
        v["red"], v["green"], v["blue"] = c.T
    head = _header_text(mesh, dtype, "binary_little_endian" if binary else "ascii").encode("ascii")
    if binary:
        body = v.tobytes()
        if mesh.faces is not None:
            f = np.empty(mesh.n_faces, dtype=[("n", "u1"), ("v", "<i4", (3,))])
            f["n"], f["v"] = 3, mesh.faces
            body += f.tobytes()
    else:
        floats = np.hstack([mesh.points] + ([mesh.normals] if mesh.normals is not None else []))
        fmt = float_format(digits)
        if mesh.colors is None:
            text = rows(floats, "", "\n", fmt, "points")
        else:
            rgb = np.stack([v["red"], v["green"], v["blue"]], axis=1)
            text = rows_with_ints(floats, rgb, "\n", fmt, "points")
        if mesh.faces is not None:
            text += rows(np.hstack([np.full((mesh.n_faces, 1), 3), mesh.faces]), "", "\n", what="faces")
        body = text.encode("ascii")
    atomic_write_bytes(path, head + body)
