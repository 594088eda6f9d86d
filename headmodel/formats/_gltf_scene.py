"""Scene graph -> glTF nodes, meshes, materials and images (the writer's geometry half).

glTF stores one attribute set per vertex, VRML indexes points and texture coordinates
separately.  Vertex k < n_points is point k (its first corner's texture coordinate); every
other (point, texture coordinate) pair a face uses becomes an extra vertex after them, and
the attribute ``_POINT`` (float) then names each vertex's point, so a reader recovers the
model's own points, in order, as the first n_points vertices.
"""

from __future__ import annotations

import mimetypes
from pathlib import Path

import numpy as np

from headmodel.formats._gltf_buffer import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, UINT, USHORT, GlbBuffer
from headmodel.geometry import axis_angle_matrix
from headmodel.scenegraph import Group, IndexedFaceSet, Shape, Transform, triangulate
import io

MM = 1e-3          # glTF is in metres


class MeshLayout:
    """How one IndexedFaceSet becomes glTF vertices.

    point_of_vertex : (Vg,) int64 the model point of each glTF vertex (identity for k < V)
    uv              : (Vg, 2) float64 or None, glTF convention (v down)
    triangles       : (T, 3) int64 glTF vertex indices
    """

    def __init__(self, ifs: IndexedFaceSet):
        n = ifs.n_points
        corners = ifs.face_index
        tex = ifs.tex_points
        tex_corner = None
        if tex is not None and len(tex):
            if ifs.tex_index is not None and len(ifs.tex_index) == len(corners):
                tex_corner = ifs.tex_index
            elif len(tex) == n:
                tex_corner = corners
        if tex_corner is None or tex_corner is corners:
            self.point_of_vertex = np.arange(n)
            vertex_of_corner = corners
            self.uv = None if tex_corner is None else _gltf_uv(tex)
        else:
            first = np.zeros(n, dtype=np.int64)          # each point's first corner's tex index
            seen = np.zeros(n, dtype=bool)
            order = np.arange(len(corners))[::-1]       # last write wins: reversed -> first corner
            first[corners[order]] = tex_corner[order]
            seen[corners] = True
            own = tex_corner == first[corners]
            pairs = np.stack([corners[~own], tex_corner[~own]], axis=1)
            extra, inverse = np.unique(pairs, axis=0, return_inverse=True) if len(pairs) else (
                np.zeros((0, 2), np.int64), np.zeros(0, np.int64))
            vertex_of_corner = corners.copy()
            vertex_of_corner[~own] = n + inverse.reshape(-1)
            self.point_of_vertex = np.concatenate([np.arange(n), extra[:, 0]])
            tex_of_vertex = np.concatenate([np.where(seen, first, 0), extra[:, 1]])
            self.uv = _gltf_uv(tex[np.clip(tex_of_vertex, 0, len(tex) - 1)])
        tri = triangulate(ifs.face_sizes, vertex_of_corner)
        self.triangles = tri if ifs.ccw else tri[:, ::-1]
        self.split = len(self.point_of_vertex) > n


def _gltf_uv(st: np.ndarray) -> np.ndarray:
    """VRML (s, t) with t up -> glTF (u, v) with v down."""
    return np.stack([st[:, 0], 1.0 - st[:, 1]], axis=1)


def point_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) unit area-weighted normals of ``points`` (V, 3) over ``triangles`` (T, 3);
    points on no triangle get +z."""
    p = points[triangles]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    out = np.zeros_like(points)
    for k in range(3):
        np.add.at(out, triangles[:, k], fn)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.where(norm > 1e-300, out / np.where(norm > 0, norm, 1.0), [0.0, 0.0, 1.0])


def srgb_to_linear(c) -> np.ndarray:
    """VRML colours are display (sRGB) values; glTF colour factors are linear."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def axis_angle_quaternion(axis_angle: np.ndarray) -> np.ndarray:
    """(4,) axis + angle -> (4,) unit quaternion x, y, z, w (glTF order)."""
    axis = np.asarray(axis_angle[:3], dtype=np.float64)
    norm = np.linalg.norm(axis)
    if norm == 0:
        return np.array([0.0, 0.0, 0.0, 1.0])
    half = 0.5 * float(axis_angle[3])
    return np.concatenate([axis / norm * np.sin(half), [np.cos(half)]])


def node_trs(tr: Transform, *, unit: float = MM) -> dict:
    """glTF translation / rotation / scale (mm times ``unit``: metres) of a VRML Transform, or ``matrix`` when a
    non-uniform scale has its own orientation (no TRS then).  VRML's centre moves into the
    translation: T.C.R.S.-C = (T + C - R S C) . R . S."""
    s = tr.scale
    skewed = tr.scale_orientation[3] % (2 * np.pi) != 0 and not np.allclose(s, s[0])
    if skewed:
        m = tr.matrix()
        m[:3, 3] *= unit
        return {"matrix": [float(x) for x in m.T.ravel()]}
    r = axis_angle_matrix(tr.rotation[:3], tr.rotation[3])
    t = (tr.translation + tr.center - r @ (s * tr.center)) * unit
    out = {}
    if np.any(t != 0):
        out["translation"] = [float(x) for x in t]
    if tr.rotation[3] % (2 * np.pi) != 0:
        out["rotation"] = [float(x) for x in axis_angle_quaternion(tr.rotation)]
    if np.any(s != 1):
        out["scale"] = [float(x) for x in s]
    return out


class SceneWriter:
    """Fills ``nodes``, ``meshes``, ``materials``, ``textures``, ``images`` from a Scene."""

    def __init__(self, buf: GlbBuffer, base_dir: Path | None):
        self.buf, self.base_dir = buf, base_dir
        self.nodes: list[dict] = []
        self.meshes: list[dict] = []
        self.materials: list[dict] = []
        self.textures: list[dict] = []
        self.images: list[dict] = []
        self.samplers: list[dict] = []
        self.node_index: dict[str, int] = {}         # DEF name -> node
        self.mesh_node: dict[str, int] = {}          # IndexedFaceSet DEF name -> node holding it
        self.mesh_index: dict[str, int] = {}
        self.layouts: dict[str, MeshLayout] = {}
        self._images: dict[str, int] = {}

    def node(self, n, add_mesh) -> int:
        """Node index of scene node ``n`` (recursively); ``add_mesh(ifs, layout, material)`` makes
        a Shape's mesh and returns its index."""
        out: dict = {}
        if isinstance(n, Shape):
            ifs = n.geometry
            out["name"] = n.name or ifs.name or f"mesh{len(self.meshes)}"
            layout = MeshLayout(ifs)
            mat = self._material(n)
            mesh = add_mesh(ifs, layout, mat)
            out["mesh"] = mesh
            idx = self._push(out)
            key = ifs.name or out["name"]
            self.mesh_node[key], self.mesh_index[key], self.layouts[key] = idx, mesh, layout
        else:
            if n.name:
                out["name"] = n.name
            if isinstance(n, Transform):
                out.update(node_trs(n))
            idx = self._push(out)
            kids = [self.node(c, add_mesh) for c in n.children if isinstance(c, (Transform, Group, Shape))]
            if kids:
                self.nodes[idx]["children"] = kids
        if out.get("name"):
            self.node_index.setdefault(out["name"], idx)
        return idx

    def _push(self, node: dict) -> int:
        self.nodes.append(node)
        return len(self.nodes) - 1

    def _material(self, shape: Shape) -> int:
        a = shape.appearance
        pbr: dict = {"metallicFactor": 0.0}
        mat: dict = {"name": f"{shape.name or shape.geometry.name or 'shape'}_material",
                     "pbrMetallicRoughness": pbr, "doubleSided": not shape.geometry.solid}
        if a is not None:
            alpha = 1.0 - float(a.transparency)
            pbr["baseColorFactor"] = [float(c) for c in srgb_to_linear(a.diffuse_color)] + [alpha]
            pbr["roughnessFactor"] = float(np.clip(1.0 - a.shininess, 0.0, 1.0))
            if any(a.emissive_color):
                mat["emissiveFactor"] = [float(c) for c in srgb_to_linear(a.emissive_color)]
            if alpha < 1.0:
                mat["alphaMode"] = "BLEND"
            tex = self._texture(a.texture_url)
            if tex is not None:
                pbr["baseColorTexture"] = {"index": tex}
        else:
            pbr["roughnessFactor"] = 0.8
        self.materials.append(mat)
        return len(self.materials) - 1

    def _texture(self, url: str | None) -> int | None:
        if not url:
            return None
        if url not in self._images:
            data, mime = image_bytes(Path(url) if Path(url).is_absolute() or self.base_dir is None
                                     else self.base_dir / url)
            if data is None:
                return None
            view = self.buf.view(data)
            self.images.append({"name": Path(url).stem, "bufferView": view, "mimeType": mime})
            if not self.samplers:
                self.samplers.append({"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497})
            self.textures.append({"source": len(self.images) - 1, "sampler": 0})
            self._images[url] = len(self.textures) - 1
        return self._images[url]

    def primitive(self, ifs: IndexedFaceSet, layout: MeshLayout, material: int) -> dict:
        """The primitive of one mesh: POSITION, NORMAL, TEXCOORD_0, COLOR_0, _POINT, indices."""
        b = self.buf
        pv = layout.point_of_vertex
        pts = ifs.points * MM
        point_tris = pv[layout.triangles]
        attrs = {"POSITION": b.accessor(pts[pv], target=ARRAY_BUFFER, min_max=True)}
        if len(point_tris):
            attrs["NORMAL"] = b.accessor(point_normals(ifs.points, point_tris)[pv], target=ARRAY_BUFFER)
        if layout.uv is not None:
            attrs["TEXCOORD_0"] = b.accessor(layout.uv, target=ARRAY_BUFFER)
        if ifs.colors is not None and len(ifs.colors) == ifs.n_points:
            attrs["COLOR_0"] = b.accessor(np.clip(ifs.colors, 0, 1)[pv], target=ARRAY_BUFFER)
        if layout.split:
            attrs["_POINT"] = b.accessor(pv.astype(np.float64), target=ARRAY_BUFFER)
        prim = {"attributes": attrs, "material": material, "mode": 4}
        if len(layout.triangles):
            comp = USHORT if len(pv) <= 65535 else UINT
            prim["indices"] = b.accessor(layout.triangles.reshape(-1), target=ELEMENT_ARRAY_BUFFER,
                                         component=comp)
        return prim


def image_bytes(path: Path) -> tuple[bytes | None, str]:
    """(PNG or JPEG bytes, mime type) of an image file; other formats converted to PNG;
    (None, '') when it cannot be read (the material colour is used then)."""
    mime = mimetypes.guess_type(path.name)[0] or ""
    try:
        data = path.read_bytes()
    except OSError:
        return None, ""
    if mime in ("image/png", "image/jpeg"):
        return data, mime

    import imageio.v3 as iio
    try:
        img = iio.imread(data)
    except (OSError, ValueError):
        return None, ""
    out = io.BytesIO()
    iio.imwrite(out, img, extension=".png")
    return out.getvalue(), "image/png"
