"""An IndexedFaceSet from its parsed VRML fields: polygons, texture coordinates, colours.

All index work is vectorized: ``coordIndex`` is split at its -1 terminators with a
cumulative sum, never polygon by polygon.  Defaults are VRML 97's (``solid TRUE``,
``creaseAngle 0``, ``ccw TRUE``), not the IndexedFaceSet dataclass's.
Normals are read for validity but not kept: the scene graph derives them from the faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.scenegraph import IndexedFaceSet

__all__ = ["build_ifs"]

_EMPTY_I = np.zeros(0, dtype=np.int64)
_OWNER = "IndexedFaceSet"


@dataclass(frozen=True)
class _Polygons:
    """coordIndex split into polygons: term (n,) its -1 terminators, keep (n,) the entries of the
    polygons kept, good (P,) which polygons are kept (3 or more vertices), face_sizes / face_index
    the kept polygons' sizes and vertex indices; texCoordIndex and colorIndex follow it."""

    term: np.ndarray
    keep: np.ndarray
    good: np.ndarray
    face_sizes: np.ndarray
    face_index: np.ndarray


def _structure(idx: np.ndarray):
    """idx (n,) with -1 terminators -> (idx ending in -1, terminator mask, polygon of each entry, sizes)."""
    if len(idx) and idx[-1] != -1:
        idx = np.append(idx, -1)
    term = idx == -1
    poly = np.cumsum(term) - term
    sizes = np.bincount(poly[~term], minlength=int(term.sum())).astype(np.int64)
    return idx, term, poly, sizes


def _check_range(lx, idx: np.ndarray, n: int, what: str, target: str, pos: int) -> None:
    if idx.size == 0:
        return
    lo, hi = int(idx.min()), int(idx.max())
    if lo < 0:
        raise lx.error(f"{what} holds the negative index {lo} (only -1 ends a polygon)", pos)
    if hi >= n:
        raise lx.error(f"{what} refers to {target} {hi}, but there are only {n}", pos)


def build_ifs(get: dict, fields: dict, leaf, lx, pos: int) -> IndexedFaceSet:
    """get: field -> value; fields: field -> (value, position); leaf: typed SFNode lookup."""
    where = {k: p for k, (_, p) in fields.items()}
    coord = leaf(fields, "coord", ("Coordinate",), _OWNER)
    points = coord.fields.get("point") if coord is not None else None
    points = np.zeros((0, 3)) if points is None else points
    ci = get.get("coordIndex", _EMPTY_I)
    idx, term, poly, sizes = _structure(ci)
    _check_range(lx, idx[~term], len(points), "coordIndex", "point", where.get("coordIndex", pos))
    good = sizes >= 3
    if np.any(sizes[~good] > 0):
        lx.warn(f"{int(np.sum(sizes[~good] > 0))} polygon(s) with fewer than 3 vertices dropped",
                where["coordIndex"])
    keep = ~term & good[poly]
    face_sizes, face_index = sizes[good], idx[keep]
    polys = _Polygons(term, keep, good, face_sizes, face_index)

    tex_points, tex_index = _tex(get, fields, leaf, lx, pos, where, polys)
    colors = _colors(get, fields, leaf, lx, pos, where, len(points), polys)
    normal = leaf(fields, "normal", ("Normal",), _OWNER)
    del normal  # type-checked above; normals are derived from the faces downstream
    return IndexedFaceSet(None, points, face_sizes, face_index, tex_points, tex_index, colors,
                          crease_angle=float(get.get("creaseAngle", 0.0)), solid=get.get("solid", True),
                          ccw=get.get("ccw", True))


def _same_structure(lx, other: np.ndarray, term: np.ndarray, what: str, pos: int) -> np.ndarray:
    oidx, oterm, _, _ = _structure(other)
    if len(oterm) != len(term) or np.any(oterm != term):
        raise lx.error(f"{what} does not have the -1 structure of coordIndex "
                       f"({int(oterm.sum())} polygons versus {int(term.sum())})", pos)
    return oidx


def _tex(get, fields, leaf, lx, pos, where, polys: _Polygons):
    term, keep, face_index = polys.term, polys.keep, polys.face_index
    tnode = leaf(fields, "texCoord", ("TextureCoordinate",), _OWNER)
    if tnode is None:
        return None, None
    tex_points = tnode.fields.get("point")
    tex_points = np.zeros((0, 2)) if tex_points is None else tex_points
    tci = get.get("texCoordIndex", _EMPTY_I)
    if len(tci) == 0:
        _check_range(lx, face_index, len(tex_points), "coordIndex (standing in for texCoordIndex)",
                     "texture coordinate", where.get("coordIndex", pos))
        return tex_points, None
    tidx = _same_structure(lx, tci, term, "texCoordIndex", where["texCoordIndex"])
    tex_index = tidx[keep]
    _check_range(lx, tidx[~term], len(tex_points), "texCoordIndex", "texture coordinate",
                 where["texCoordIndex"])
    return tex_points, tex_index


def _colors(get, fields, leaf, lx, pos, where, n_points, polys: _Polygons):
    """(V, 3) per-vertex colours; per-face or indexed colours are scattered onto the vertices."""
    term, keep, good = polys.term, polys.keep, polys.good
    face_sizes, face_index = polys.face_sizes, polys.face_index
    cnode = leaf(fields, "color", ("Color",), _OWNER)
    if cnode is None:
        return None
    C = cnode.fields.get("color")
    C = np.zeros((0, 3)) if C is None else np.clip(C, 0.0, 1.0)
    cidx = get.get("colorIndex", _EMPTY_I)
    cpos = where.get("colorIndex", where["color"])
    if get.get("colorPerVertex", True):
        if len(cidx) == 0:
            _check_range(lx, face_index, len(C), "coordIndex (standing in for colorIndex)", "colour",
                         where.get("coordIndex", pos))
            if len(C) >= n_points:
                return C[:n_points]
            corner = C[face_index]
        else:
            full = _same_structure(lx, cidx, term, "colorIndex", cpos)
            _check_range(lx, full[~term], len(C), "colorIndex", "colour", cpos)
            corner = C[full[keep]]
    else:
        if len(cidx):
            if len(cidx) < len(good):
                raise lx.error(f"colorIndex has {len(cidx)} entries for {len(good)} polygons", cpos)
            face_c = cidx[: len(good)][good]
        else:
            face_c = np.flatnonzero(good)
        _check_range(lx, face_c, len(C), "colorIndex" if len(cidx) else "the polygons", "colour", cpos)
        corner = C[np.repeat(face_c, face_sizes)]
    colors = np.full((n_points, 3), 0.8)
    colors[face_index] = corner
    if not np.allclose(colors[face_index], corner):
        lx.warn("per-face or indexed colours approximated by per-vertex colours", where["color"])
    return colors
