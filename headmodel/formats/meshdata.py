"""MeshData: the one flat result of reading any mesh or scan file, and conversions.

A scan is just points, maybe triangles, colours, normals and a texture; the scene graph's
names and polygons only matter for our own models, so every format can be read to this.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, polygons_from_faces

__all__ = ["MeshData", "mesh_from_scene", "scene_from_mesh", "as_scene", "as_mesh", "resolve_texture"]


def _arr(a, dtype, cols: int, what: str, rows: int | None = None):
    if a is None:
        return None
    a = np.ascontiguousarray(a, dtype=dtype)
    if a.ndim != 2 or a.shape[1] != cols or (rows is not None and len(a) != rows):
        want = f"({rows if rows is not None else 'n'}, {cols})"
        raise ValueError(f"MeshData.{what} must be {want}, got shape {a.shape}")
    return a


@dataclass
class MeshData:
    """A triangle mesh or a point cloud.

    points     : (N, 3) float64
    faces      : (F, 3) int64 or None (None: a point cloud)
    colors     : (N, 3) float64 in [0, 1] or None, per point
    normals    : (N, 3) float64 or None, per point
    tex_points : (T, 2) float64 or None, texture coordinates (u, v)
    tex_faces  : (F, 3) int64 or None, indices into ``tex_points`` per triangle corner
    texture    : path of the texture image, or None
    """

    points: np.ndarray
    faces: np.ndarray | None = None
    colors: np.ndarray | None = None
    normals: np.ndarray | None = None
    tex_points: np.ndarray | None = None
    tex_faces: np.ndarray | None = None
    texture: str | None = None

    def __post_init__(self) -> None:
        self.points = _arr(self.points, np.float64, 3, "points")
        n = len(self.points)
        self.faces = _arr(self.faces, np.int64, 3, "faces")
        self.colors = _arr(self.colors, np.float64, 3, "colors", n)
        self.normals = _arr(self.normals, np.float64, 3, "normals", n)
        self.tex_points = _arr(self.tex_points, np.float64, 2, "tex_points")
        nf = None if self.faces is None else len(self.faces)
        self.tex_faces = _arr(self.tex_faces, np.int64, 3, "tex_faces", nf)
        if self.faces is not None and self.faces.size and (self.faces.min() < 0 or self.faces.max() >= n):
            raise ValueError(f"MeshData.faces index outside the {n} points")

    @property
    def is_point_cloud(self) -> bool:
        return self.faces is None

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return 0 if self.faces is None else len(self.faces)


def mesh_from_scene(scene: Scene) -> MeshData:
    """All Shapes flattened into world coordinates and fan-triangulated, in file order.

    Colours (texture coordinates) are kept only if every Shape has them; ``texture`` is the
    first ImageTexture url met, as written in the file.
    """
    pts, tris, cols, tpts, ttris = [], [], [], [], []
    n = nt = 0
    texture = None
    for shape, m in scene.shapes():
        g = shape.geometry
        pts.append(g.points @ m[:3, :3].T + m[:3, 3])
        tris.append(g.triangles() + n)
        cols.append(g.colors)
        tt = g.tex_triangles()
        if tt is not None:
            tpts.append(g.tex_points)
            ttris.append(tt + nt)
            nt += len(g.tex_points)
        n += len(g.points)
        if texture is None and shape.appearance is not None:
            texture = shape.appearance.texture_url
    if not pts:
        return MeshData(np.zeros((0, 3)))
    colors = np.concatenate(cols) if all(c is not None for c in cols) else None
    has_tex = len(ttris) == len(pts)
    faces = np.concatenate(tris)
    return MeshData(np.concatenate(pts), faces if len(faces) else None, colors,
                    tex_points=np.concatenate(tpts) if has_tex else None,
                    tex_faces=np.concatenate(ttris) if has_tex else None, texture=texture)


def resolve_texture(mesh: MeshData, path: Path) -> MeshData:
    """Make a relative texture file name relative to the directory of ``path`` (a URL stays)."""
    if mesh.texture and "://" not in mesh.texture and not Path(mesh.texture).is_absolute():
        mesh.texture = str(Path(path).parent / mesh.texture)
    return mesh


def scene_from_mesh(mesh: MeshData, name: str = "Mesh") -> Scene:
    """A Scene with one Shape holding ``mesh`` as an IndexedFaceSet DEF ``name``.

    A point cloud becomes an IndexedFaceSet with no polygons.  Texture coordinates are
    kept (tex_index from ``tex_faces``); normals are dropped (the scene graph derives them).
    """
    faces = mesh.faces if mesh.faces is not None else np.zeros((0, 3), dtype=np.int64)
    sizes, index = polygons_from_faces(faces)
    tex_index = None
    if mesh.tex_points is not None and mesh.tex_faces is not None:
        tex_index = mesh.tex_faces.reshape(-1)
    ifs = IndexedFaceSet(name, mesh.points, sizes, index,
                         tex_points=mesh.tex_points if tex_index is not None else None,
                         tex_index=tex_index, colors=mesh.colors)
    app = Appearance(texture_url=mesh.texture) if mesh.texture else None
    return Scene(roots=[Shape(f"{name}Shape", ifs, app)])


def as_scene(obj) -> Scene:
    """A Scene from a Scene, an IndexedFaceSet, a Shape or a MeshData."""
    if isinstance(obj, Scene):
        return obj
    if isinstance(obj, Shape):
        return Scene(roots=[obj])
    if isinstance(obj, IndexedFaceSet):
        return Scene(roots=[Shape(f"{obj.name}Shape" if obj.name else None, obj)])
    if isinstance(obj, MeshData):
        return scene_from_mesh(obj)
    raise TypeError(f"expected a Scene, Shape, IndexedFaceSet or MeshData, got {type(obj).__name__}")


def as_mesh(obj) -> MeshData:
    """A MeshData from a MeshData, a Scene, a Shape, an IndexedFaceSet or a (V (N, 3), F (F, 3)) pair."""
    if isinstance(obj, MeshData):
        return obj
    if isinstance(obj, tuple) and len(obj) == 2:
        return MeshData(obj[0], obj[1])
    return mesh_from_scene(as_scene(obj))
