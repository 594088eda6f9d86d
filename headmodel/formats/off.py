"""OFF (Object File Format, Geomview): ``OFF`` / ``COFF`` text meshes.

Read and written by us: open3d and pymeshlab both crashed the process (segmentation fault)
on corrupt OFF files while fuzzing, and open3d reads coordinates as float32.  All vertex
numbers are converted by one numpy call; faces of one size too (mixed sizes: a line loop).
Polygons are fan-triangulated on reading; COFF colours (0..255 or 0..1) are kept.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text
from headmodel.errors import InputError
from headmodel.formats._files import read_bytes
from headmodel.formats._obj_parse import numbers_per_line
from headmodel.formats._text import float_format, rows, rows_with_ints
from headmodel.formats.meshdata import MeshData, as_mesh
from headmodel.scenegraph import triangulate

__all__ = ["read", "read_mesh", "write"]


def _lines(data: bytes) -> tuple[list[str], list[int]]:
    """Non-empty lines without comments, and their line numbers."""
    out, nos = [], []
    for no, line in enumerate(data.decode("latin-1").splitlines(), 1):
        if "#" in line:
            line = line.split("#", 1)[0]
        if line.strip():
            out.append(line), nos.append(no)
    return out, nos


def _header(lines: list[str], nos: list[int], path) -> tuple[str, int, int, int]:
    """(keyword, vertex count, face count, index of the first vertex line)."""
    words = lines[0].split() if lines else []
    if not words or words[0] not in ("OFF", "COFF"):
        found = words[0] if words else ""
        raise InputError(f"not an OFF file: expected 'OFF' or 'COFF' first, found {found[:20]!r}", path=path, line=1)
    counts, first = words[1:], 1
    if len(counts) < 2 and len(lines) > 1:
        counts, first = lines[1].split(), 2
    try:
        nv, nf = int(counts[0]), int(counts[1])
    except (IndexError, ValueError):
        raise InputError("OFF header needs the vertex, face and edge counts", path=path,
                         line=nos[min(first, len(nos)) - 1]) from None
    if nv <= 0 or nf < 0:
        raise InputError(f"OFF file announces {nv} vertices and {nf} faces; need at least one vertex", path=path)
    if len(lines) < first + nv + nf:
        raise InputError(f"OFF file is truncated: {nv} vertex and {nf} face lines announced, "
                         f"{len(lines) - first} found", path=path)
    return words[0], nv, nf, first


def _faces(lines: list[str], nos: list[int], nv: int, path) -> tuple[np.ndarray, np.ndarray]:
    """(sizes (F,), index (sum,)) from ``k i1 .. ik [colour]`` lines."""
    vals, counts = numbers_per_line(lines, nos, "face", path)
    starts = np.cumsum(counts) - counts
    sizes = vals[starts]
    if np.all(counts == sizes + 1):  # one polygon size, no face colours: slice in bulk
        index = np.delete(vals, starts)
    else:
        if np.any(sizes + 1 > counts):
            k = int(np.argmax(sizes + 1 > counts))
            raise InputError(f"face line announces {vals[starts[k]]:g} corners but has fewer", path=path,
                             line=nos[k])
        index = np.concatenate([vals[s + 1: s + 1 + int(k)] for s, k in zip(starts.tolist(), sizes.tolist())])
    bad = (sizes < 3) | (sizes != np.round(sizes))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"a face needs a whole number of at least 3 corners, found {sizes[k]:g}", path=path,
                         line=nos[k])
    if index.size and (index.min() < 0 or index.max() >= nv or np.any(index != np.round(index))):
        raise InputError(f"a face refers to a vertex outside 0..{nv - 1}", path=path)
    return sizes.astype(np.int64), index.astype(np.int64)


def read(path) -> MeshData:
    """points (N, 3) float64, faces (F, 3) int64 (polygons fan-triangulated), COFF colours (N, 3)."""
    path = Path(path)
    lines, nos = _lines(read_bytes(path, "OFF"))
    keyword, nv, nf, first = _header(lines, nos, path)
    vlines, vnos = lines[first: first + nv], nos[first: first + nv]
    vals, counts = numbers_per_line(vlines, vnos, "vertex", path)
    need = (6, 7) if keyword == "COFF" else (3,)
    if not np.all(np.isin(counts, need)):
        k = int(np.argmax(~np.isin(counts, need)))
        raise InputError(f"{keyword} vertex line needs {' or '.join(map(str, need))} numbers, found {counts[k]}",
                         path=path, line=vnos[k])
    starts = np.cumsum(counts) - counts
    points = vals[starts[:, None] + np.arange(3)]
    colors = None
    if keyword == "COFF":
        colors = vals[starts[:, None] + np.arange(3, 6)]
        colors = np.clip(colors / 255.0 if colors.max() > 1.0 else colors, 0.0, 1.0)
    if nf == 0:
        return MeshData(points, None, colors)
    sizes, index = _faces(lines[first + nv: first + nv + nf], nos[first + nv: first + nv + nf], nv, path)
    return MeshData(points, triangulate(sizes, index), colors)


read_mesh = read


def write(path, data, *, digits: int | None = None) -> None:
    """Write a mesh (MeshData, Scene, IndexedFaceSet or (V, F)) as OFF/COFF text, atomically."""
    mesh = as_mesh(data)
    faces = mesh.faces if mesh.faces is not None else np.zeros((0, 3), dtype=np.int64)  # 0 faces: a point cloud
    fmt = float_format(digits)
    if mesh.colors is None:
        head, verts = "OFF", rows(mesh.points, "", "\n", fmt, "points")
    else:
        rgba = np.hstack([np.clip(np.rint(mesh.colors * 255.0), 0, 255), np.full((mesh.n_points, 1), 255)])
        head, verts = "COFF", rows_with_ints(mesh.points, rgba, "\n", fmt, "points")
    text = f"{head}\n{mesh.n_points} {len(faces)} 0\n" + verts
    text += rows(np.hstack([np.full((len(faces), 1), 3), faces]), "", "\n", what="faces")
    atomic_write_text(path, text)
