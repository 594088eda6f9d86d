"""Wavefront OBJ: polygons kept (quads stay quads), ``vt`` with their own index, groups.

Reading keeps one Shape per ``g``/``o`` group (its IndexedFaceSet DEF'd with the group
name; faces before any group form an unnamed one).  A file with a single group keeps every
``v`` line in order, so a same-topology export of the generic head has the head's vertex
order; with several groups each gets the vertices its faces use, in file order.  Vertex
colours are the common ``v x y z r g b`` extension (0..255 values are scaled to 0..1).
``mtllib``/``usemtl`` give each Shape its ``Kd`` colour and ``map_Kd`` texture.
The numbers of all ``v``, ``vt`` and ``f`` lines are converted in bulk by numpy.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text
from headmodel.errors import InputError
from headmodel.formats._obj_parse import ObjArrays, parse_obj
from headmodel.formats._text import float_format, rows
from headmodel.formats.meshdata import MeshData, as_scene, mesh_from_scene, resolve_texture
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape

__all__ = ["read", "read_arrays", "read_mesh", "write", "ObjArrays"]


def _text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8", "replace")
    except OSError as e:
        raise InputError(f"cannot read the OBJ file: {e.strerror or e}", path=path) from None


def read_arrays(path) -> ObjArrays:
    """The file's arrays with global 0-based indices.

    returns ObjArrays: points (V, 3), colors (V, 3) or None (NaN rows where a ``v`` line has
    none), tex_points (T, 2) or None, face_sizes (P,), face_index (sum,), tex_index (sum,)
    or None (-1 where a face has no ``vt``), face_group (P,) into ``groups`` (names or
    None), face_material (P,) into ``materials`` (-1: none), mtllib (file names).
    """
    path = Path(path)
    return parse_obj(_text(path), path)


def _subset(a: ObjArrays, faces: np.ndarray, whole: bool):
    """Points, colours and polygons of the faces ``faces`` (P_g,), reindexed unless ``whole``."""
    starts = np.concatenate([[0], np.cumsum(a.face_sizes)])
    sizes = a.face_sizes[faces]
    corners = np.repeat(starts[faces], sizes) + (np.arange(sizes.sum()) - np.repeat(np.cumsum(sizes) - sizes, sizes))
    vi = a.face_index[corners]
    ti = None if a.tex_index is None else a.tex_index[corners]
    if ti is not None and (ti < 0).any():
        ti = None
    if whole:
        used, index = np.arange(len(a.points)), vi
    else:
        used, index = np.unique(vi, return_inverse=True)
    colors = None if a.colors is None else a.colors[used]
    if colors is not None and np.isnan(colors).any():
        colors = None
    tex_points = tex_index = None
    if ti is not None:
        tused, tex_index = (np.arange(len(a.tex_points)), ti) if whole else np.unique(ti, return_inverse=True)
        tex_points = a.tex_points[tused]
    return a.points[used], sizes, index, tex_points, tex_index, colors


def _read_mtl(path: Path, names: list[str]) -> dict[str, Appearance]:
    """newmtl -> Appearance (Kd, map_Kd) from the ``mtllib`` files next to ``path``."""
    out: dict[str, Appearance] = {}
    for name in names:
        mtl = path.parent / name
        try:
            lines = mtl.read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            warnings.warn(f"{path}: mtllib {name} not found; materials and textures ignored", stacklevel=3)
            continue
        cur = None
        for line in lines:
            tag, _, rest = line.strip().partition(" ")
            if tag == "newmtl":
                cur = out.setdefault(rest.strip(), Appearance())
            elif cur is not None and tag == "Kd":
                try:
                    cur.diffuse_color = tuple(float(x) for x in rest.split()[:3])
                except ValueError:
                    raise InputError(f"Kd needs three numbers, found {rest.strip()!r}", path=mtl) from None
            elif cur is not None and tag == "map_Kd" and rest.strip():
                cur.texture_url = rest.split()[-1]
    return out


def read(path) -> Scene:
    """The OBJ file as a Scene: one Shape per group, its IndexedFaceSet DEF'd with the group name."""
    path = Path(path)
    a = read_arrays(path)
    mats = _read_mtl(path, a.mtllib) if a.mtllib else {}
    present = [g for g in range(len(a.groups)) if np.any(a.face_group == g)]
    if not present:  # no faces: the points alone (a point cloud)
        ifs = IndexedFaceSet(None, a.points, np.zeros(0, np.int64), np.zeros(0, np.int64),
                             colors=None if a.colors is None or np.isnan(a.colors).any() else a.colors)
        return Scene(roots=[Shape(None, ifs)])
    roots = []
    for g in present:
        faces = np.flatnonzero(a.face_group == g)
        pts, sizes, index, tp, ti, col = _subset(a, faces, whole=len(present) == 1)
        m = a.face_material[faces[0]]
        app = mats.get(a.materials[m]) if m >= 0 else None
        ifs = IndexedFaceSet(a.groups[g], pts, sizes, index, tp, ti, col)
        roots.append(Shape(None, ifs, None if app is None else dataclasses.replace(app)))
    return Scene(roots=roots)


def read_mesh(path) -> MeshData:
    """All groups as one fan-triangulated MeshData (points (N, 3), faces (F, 3), ...)."""
    path = Path(path)
    return resolve_texture(mesh_from_scene(read(path)), path)


def _faces_text(sizes: np.ndarray, index: np.ndarray, tex_index: np.ndarray | None) -> str:
    """``f a b c`` or ``f a/t b/t c/t`` lines (1-based), one ``%`` operation for all faces."""
    if len(sizes) == 0:
        return ""
    corner = " %d/%d" if tex_index is not None else " %d"
    templates: dict[int, str] = {}
    fmt = "".join(templates.setdefault(k, "f" + corner * k + "\n") for k in sizes.tolist())
    vals = index + 1 if tex_index is None else np.stack([index + 1, tex_index + 1], axis=1).ravel()
    return fmt % tuple(vals.tolist())


def write(path, data, *, digits: int | None = None) -> None:
    """Write a Scene, Shape, IndexedFaceSet or MeshData as OBJ (atomically).

    Each Shape becomes a group ``g <IndexedFaceSet name>`` with its points in world
    coordinates; colours go on the ``v`` lines; a Shape with an Appearance gets a material
    in ``<stem>.mtl`` written next to the file.  Floats are exact unless ``digits`` is given.
    """
    path = Path(path)
    scene = as_scene(data)
    fmt = float_format(digits)
    shapes = scene.shapes()
    out = ["# written by headforge\n"]
    body, mtl = [], []
    nv = nt = 0
    for k, (shape, m) in enumerate(shapes):
        g = shape.geometry
        name = g.name or (f"mesh{k}" if len(shapes) > 1 else None)
        if name:
            body.append(f"g {name}\n")
        if shape.appearance is not None:
            mtl.append(_material(f"material{len(mtl)}", shape.appearance))
            body.append(f"usemtl material{len(mtl) - 1}\n")
        pts = g.points @ m[:3, :3].T + m[:3, 3]
        vals = pts if g.colors is None else np.hstack([pts, g.colors])
        body.append(rows(vals, "v ", "\n", fmt, f"points of {name or 'mesh'}"))
        tex = g.tex_points is not None
        if tex:
            body.append(rows(g.tex_points, "vt ", "\n", fmt, f"tex_points of {name or 'mesh'}"))
        ti = (g.tex_index if g.tex_index is not None else g.face_index) + nt if tex else None
        body.append(_faces_text(g.face_sizes, g.face_index + nv, ti))
        nv += len(g.points)
        nt += len(g.tex_points) if tex else 0
    if mtl:
        mtl_path = path.with_suffix(".mtl")
        atomic_write_text(mtl_path, "".join(mtl))
        out.append(f"mtllib {mtl_path.name}\n")
    atomic_write_text(path, "".join(out + body))


def _material(name: str, app: Appearance) -> str:
    text = f"newmtl {name}\nKd {' '.join(repr(float(c)) for c in app.diffuse_color)}\n"
    return text + (f"map_Kd {app.texture_url}\n" if app.texture_url else "") + "\n"
