"""PLY (Stanford polygon file): scans and meshes, ASCII or binary.

Reading goes through open3d (polygons are fan-triangulated, a file without faces is a
point cloud) after this module has checked the header itself, so a garbled or truncated
file is an InputError instead of open3d's silent empty result.  Writing is our own:
one numpy structured array per element, so binary output is exact and fast.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from headmodel.atomic import atomic_write_bytes
from headmodel.errors import InputError
from headmodel.formats._open3d import o3d_mesh, o3d_point_cloud, read_bytes
from headmodel.formats._text import float_format, rows, rows_with_ints
from headmodel.formats.meshdata import MeshData, as_mesh, resolve_texture

__all__ = ["read", "read_mesh", "write", "read_header", "PlyHeader"]

_TYPES = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8", "int16",
          "uint16", "int32", "uint32", "float32", "float64"}
_SIZES = {"char": 1, "uchar": 1, "int8": 1, "uint8": 1, "short": 2, "ushort": 2, "int16": 2, "uint16": 2,
          "int": 4, "uint": 4, "int32": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8}
_FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
_END = re.compile(rb"end_header[ \t]*\r?\n")


class PlyHeader(NamedTuple):
    format: str
    elements: list  # (name, count, [property names]) in file order
    vertex_bytes: int | None  # size of one vertex record in a binary file (None: has lists)
    size: int  # bytes of the header
    comments: list


def read_header(data: bytes, path=None) -> PlyHeader:
    """Parse and check a PLY header (the first bytes of the file)."""
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r\n")):
        found = data[:20].decode("latin-1").split("\n")[0]
        raise InputError(f"not a PLY file: expected 'ply' on the first line, found {found!r}", path=path, line=1)
    m = _END.search(data, 0, 1 << 20)
    if m is None:
        raise InputError("PLY header has no 'end_header' line", path=path)
    fmt, elements, comments = None, [], []
    lines = data[: m.start()].decode("latin-1").splitlines()
    for no, line in enumerate(lines[1:], 2):
        words = line.split()
        if not words or words[0] in ("obj_info",):
            continue
        if words[0] == "comment":
            comments.append(line.strip()[len("comment"):].strip())
        elif words[0] == "format" and len(words) == 3 and words[1] in _FORMATS:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), [], []))
        elif (words[0] == "property" and elements and
              ((len(words) == 3 and words[1] in _TYPES) or
               (len(words) == 5 and words[1] == "list" and words[2] in _TYPES and words[3] in _TYPES))):
            elements[-1][2].append(words[-1])
            elements[-1][3].append(words[1:-1])
        else:
            raise InputError(f"unexpected PLY header line {line.strip()!r}", path=path, line=no)
    if fmt is None:
        raise InputError("PLY header has no valid 'format' line (ascii, binary_little_endian or "
                         "binary_big_endian)", path=path)
    vertex_bytes = None
    for name, _, _, types in elements:
        if name == "vertex" and all(len(t) == 1 for t in types):
            vertex_bytes = sum(_SIZES[t[0]] for t in types)
    return PlyHeader(fmt, [(n, c, p) for n, c, p, _ in elements], vertex_bytes, m.end(), comments)


def _count(h: PlyHeader, name: str) -> int:
    return sum(c for n, c, _ in h.elements if n == name)


def read(path) -> MeshData:
    """The mesh or point cloud in a PLY file.

    returns MeshData: points (N, 3); faces (F, 3) (polygons fan-triangulated) or None for a
    file with no faces; colors (N, 3) in [0, 1] and normals (N, 3) when the file has them;
    ``texture`` from a ``comment TextureFile <name>`` line (MeshLab's convention).
    """
    path = Path(path)
    data = read_bytes(path, "PLY")
    h = read_header(data, path)
    nv, nf = _count(h, "vertex"), _count(h, "face")
    if nv == 0:
        raise InputError("PLY file has no vertices", path=path)
    if h.format != "ascii" and h.vertex_bytes is not None and len(data) < h.size + nv * h.vertex_bytes:
        raise InputError(f"PLY file is truncated: {nv} vertices of {h.vertex_bytes} bytes need "
                         f"{h.size + nv * h.vertex_bytes} bytes, the file has {len(data)}", path=path)
    mesh = o3d_mesh(path, "PLY", nv) if nf else o3d_point_cloud(path, "PLY", nv)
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
