"""The personalized model as a scene graph: Transforms, Shapes and IndexedFaceSets.

The data model is deliberately thin: every IndexedFaceSet holds plain numpy arrays
(``points`` (V, 3) float64, polygons as ``face_sizes`` (P,) int64 + ``face_index``
(sum(face_sizes),) int64), and nodes are small dataclasses that only group them.
Nodes are found by DEF name through :meth:`Scene.node`; every DEF name is unique.

Coordinates are millimetres, y up, the face looking along +z, +x the face's own left.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Iterator

import numpy as np

from headmodel.geometry import axis_angle_matrix

__all__ = [
    "IndexedFaceSet",
    "Appearance",
    "Shape",
    "Transform",
    "Group",
    "Scene",
    "polygons_from_faces",
    "triangulate",
]


def polygons_from_faces(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, k) int faces -> (face_sizes (F,) int64, face_index (F*k,) int64)."""
    faces = np.asarray(faces, dtype=np.int64)
    if faces.ndim != 2:
        raise ValueError(f"faces must be (F, k), got shape {faces.shape}")
    return np.full(len(faces), faces.shape[1], dtype=np.int64), faces.reshape(-1).copy()


def triangulate(face_sizes: np.ndarray, face_index: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons.

    face_sizes : (P,) int64, each >= 3
    face_index : (sum(face_sizes),) int64
    returns    : (T, 3) int64 with T = sum(face_sizes - 2)
    """
    sizes = np.asarray(face_sizes, dtype=np.int64)
    index = np.asarray(face_index, dtype=np.int64)
    if len(sizes) == 0:
        return np.zeros((0, 3), dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    n_tri = sizes - 2
    poly = np.repeat(np.arange(len(sizes)), n_tri)
    # k-th triangle of a polygon is (v0, v(k+1), v(k+2))
    k = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    s = starts[poly]
    return np.stack([index[s], index[s + k + 1], index[s + k + 2]], axis=1)


@dataclass
class IndexedFaceSet:
    """One polygon mesh of the head (VRML 97 IndexedFaceSet).

    points     : (V, 3) float64, model units (mm)
    face_sizes : (P,) int64, vertices per polygon (3 or 4 in our heads, any >= 3 allowed)
    face_index : (sum(face_sizes),) int64, indices into ``points``
    tex_points : (T, 2) float64 or None, texture coordinates (u, v)
    tex_index  : (sum(face_sizes),) int64 or None; same layout as face_index.  None with
                 tex_points set means texture coordinates are indexed like the points.
    colors     : (V, 3) float64 in [0, 1] or None, per-vertex colours
    """

    name: str | None
    points: np.ndarray
    face_sizes: np.ndarray
    face_index: np.ndarray
    tex_points: np.ndarray | None = None
    tex_index: np.ndarray | None = None
    colors: np.ndarray | None = None
    crease_angle: float = 1.2
    solid: bool = False
    ccw: bool = True

    def __post_init__(self) -> None:
        self.points = np.ascontiguousarray(self.points, dtype=np.float64).reshape(-1, 3)
        self.face_sizes = np.asarray(self.face_sizes, dtype=np.int64).reshape(-1)
        self.face_index = np.asarray(self.face_index, dtype=np.int64).reshape(-1)
        if self.tex_points is not None:
            self.tex_points = np.asarray(self.tex_points, dtype=np.float64).reshape(-1, 2)
        if self.tex_index is not None:
            self.tex_index = np.asarray(self.tex_index, dtype=np.int64).reshape(-1)
        if self.colors is not None:
            self.colors = np.asarray(self.colors, dtype=np.float64).reshape(-1, 3)

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return len(self.face_sizes)

    def triangles(self) -> np.ndarray:
        """(T, 3) int64 fan triangulation of the polygons."""
        return triangulate(self.face_sizes, self.face_index)

    def polygons(self) -> list[np.ndarray]:
        """The polygons as a list of index arrays (for writers and tests, not hot paths)."""
        return np.split(self.face_index, np.cumsum(self.face_sizes)[:-1])

    def tex_triangles(self) -> np.ndarray | None:
        """(T, 3) int64 texture-coordinate indices matching :meth:`triangles`, or None."""
        if self.tex_points is None:
            return None
        idx = self.tex_index if self.tex_index is not None else self.face_index
        return triangulate(self.face_sizes, idx)


@dataclass
class Appearance:
    """Material and texture of a Shape (VRML 97 Appearance/Material/ImageTexture)."""

    diffuse_color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    specular_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive_color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ambient_intensity: float = 0.2
    shininess: float = 0.2
    transparency: float = 0.0
    texture_url: str | None = None


@dataclass
class Shape:
    name: str | None
    geometry: IndexedFaceSet
    appearance: Appearance | None = None


@dataclass
class Transform:
    """VRML 97 Transform: P' = T . C . R . SR . S . -SR . -C . P.

    translation, center, scale : (3,) float64; rotation, scale_orientation : (4,) axis + angle (rad)
    """

    name: str | None
    children: list = field(default_factory=list)
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))

    def __post_init__(self) -> None:
        for name, n in (("translation", 3), ("rotation", 4), ("scale", 3), ("center", 3),
                        ("scale_orientation", 4)):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.float64).reshape(n))

    def matrix(self) -> np.ndarray:
        """(4, 4) float64 local-to-parent matrix."""
        return transform_matrix(self.translation, self.rotation, self.scale, self.center,
                                self.scale_orientation)


@dataclass
class Group:
    name: str | None
    children: list = field(default_factory=list)


Node = Transform | Group | Shape


def transform_matrix(translation, rotation, scale, center, scale_orientation) -> np.ndarray:
    """(4, 4) matrix of a VRML Transform's fields (see :class:`Transform`)."""

    def mat(r3: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = r3
        if t is not None:
            m[:3, 3] = t
        return m

    T = mat(np.eye(3), translation)
    C = mat(np.eye(3), center)
    Ci = mat(np.eye(3), -np.asarray(center))
    R = mat(axis_angle_matrix(rotation[:3], rotation[3]))
    SR = mat(axis_angle_matrix(scale_orientation[:3], scale_orientation[3]))
    S = mat(np.diag(scale))
    return T @ C @ R @ SR @ S @ SR.T @ Ci


@dataclass
class Scene:
    """A head model: the root nodes and the DEF-name index over them.

    ``info`` holds free-form metadata (WorldInfo title/info strings).
    """

    roots: list = field(default_factory=list)
    info: list[str] = field(default_factory=list)
    title: str | None = None

    # -- traversal ------------------------------------------------------------------
    def walk(self) -> Iterator[tuple[Node, np.ndarray, tuple]]:
        """Yield (node, world matrix (4, 4), ancestors tuple) in file order."""
        stack = [(n, np.eye(4), ()) for n in reversed(self.roots)]
        while stack:
            node, parent_m, anc = stack.pop()
            m = parent_m @ node.matrix() if isinstance(node, Transform) else parent_m
            yield node, m, anc
            for child in reversed(getattr(node, "children", [])):
                stack.append((child, m, anc + (node,)))

    def names(self) -> dict[str, object]:
        """DEF name -> node, for Transforms, Groups, Shapes and IndexedFaceSets."""
        out: dict[str, object] = {}
        for node, _, _ in self.walk():
            if node.name:
                out[node.name] = node
            if isinstance(node, Shape) and node.geometry.name:
                out[node.geometry.name] = node.geometry
        return out

    def node(self, name: str):
        """The node with DEF ``name``; KeyError naming the known DEF names otherwise."""
        names = self.names()
        if name not in names:
            raise KeyError(f"no node DEF {name!r} in the model (have: {', '.join(sorted(names))})")
        return names[name]

    def meshes(self) -> dict[str, IndexedFaceSet]:
        """DEF name -> IndexedFaceSet, in file order (unnamed meshes get 'mesh<k>')."""
        out: dict[str, IndexedFaceSet] = {}
        for node, _, _ in self.walk():
            if isinstance(node, Shape):
                key = node.geometry.name or f"mesh{len(out)}"
                out[key] = node.geometry
        return out

    def shapes(self) -> list[tuple[Shape, np.ndarray]]:
        """All Shapes with their world matrices (4, 4)."""
        return [(n, m) for n, m, _ in self.walk() if isinstance(n, Shape)]

    def world_matrix(self, name: str) -> np.ndarray:
        """(4, 4) matrix taking the named node's local coordinates to world coordinates.

        For a Transform this includes its own fields (its children's frame); for a Shape
        or IndexedFaceSet it is the frame its points are given in.
        """
        for node, m, _ in self.walk():
            if node.name == name or (isinstance(node, Shape) and node.geometry.name == name):
                return m
        raise KeyError(f"no node DEF {name!r} in the model")

    def world_points(self, name: str) -> np.ndarray:
        """(V, 3) float64 points of the named IndexedFaceSet in world coordinates."""
        ifs = self.node(name)
        if not isinstance(ifs, IndexedFaceSet):
            raise TypeError(f"{name!r} is not an IndexedFaceSet")
        m = self.world_matrix(name)
        return ifs.points @ m[:3, :3].T + m[:3, 3]

    def copy(self) -> "Scene":
        """A deep copy (arrays copied), safe to deform."""
        return copy.deepcopy(self)
