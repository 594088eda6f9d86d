"""Reading a HeadForge .glb back: the scene graph, its morph targets, and a player of them.

:func:`read` gives a :class:`GlbModel`; :meth:`GlbModel.pose` plays FAP values the way an
engine would, from the file alone: each target's weight from its extras record
(``clamp((v - start) / (end - start), 0, 1)``, the outermost interval of a parameter
unclamped above) and each driven node's TRS from its ``drives``.  Triangles come back as
triangles (the model's quads are fan-split by the writer); points, texture coordinates and
node names are the model's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.fap_values import FAPValues, as_fap_values
from headmodel.faps import expression_number, viseme_number
from headmodel.formats._gltf_buffer import parse_glb, read_accessor, view_bytes
from headmodel.formats._gltf_scene import MM, linear_to_srgb
from headmodel.geometry import axis_angle_matrix, matrix_axis_angle
from headmodel.scenegraph import Appearance, IndexedFaceSet, Scene, Shape, Transform

__all__ = ["GlbMesh", "GlbModel", "read", "read_scene", "quaternion_axis_angle", "parse_glb", "read_accessor"]

_INTENSITY_MAX = 63.0


@dataclass
class GlbMesh:
    """One glTF mesh as the model's IndexedFaceSet plus its targets.

    ifs     : IndexedFaceSet (points mm: the first ``pointCount`` vertices)
    targets : (n_targets, V, 3) float64 displacements at weight 1, mm, per model point
    names   : target names (extras.targetNames); records: extras.headforge.targets
    """

    ifs: IndexedFaceSet
    targets: np.ndarray
    names: list
    records: list


def quaternion_axis_angle(q) -> np.ndarray:
    """(4,) x, y, z, w -> (4,) axis + angle (rad)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q)
    s = np.linalg.norm(q[:3])
    if s < 1e-15:
        return np.array([0.0, 0.0, 1.0, 0.0])
    return np.concatenate([q[:3] / s, [2.0 * np.arctan2(s, q[3])]])


class GlbModel:
    """A .glb read back.  ``scene`` is the neutral scene (mm); ``meshes`` mesh name ->
    GlbMesh; ``drives`` node name -> (drives, vrml fields) from node extras;
    ``animations`` the glTF animations as parsed JSON."""

    def __init__(self, path: Path, image_dir: Path | None = None):
        try:
            self.doc, self.binary = parse_glb(Path(path).read_bytes())
        except OSError as e:
            raise InputError(f"cannot read: {e.strerror or e}", path=path) from None
        except ValueError as e:
            raise InputError(str(e), path=path) from None
        self.path = Path(path)
        try:
            self._load(image_dir)
        except (KeyError, IndexError, TypeError, ValueError) as e:
            raise InputError(f"not a glTF file this reader understands ({type(e).__name__}: {e})",
                             path=path) from None

    def _load(self, image_dir: Path | None) -> None:
        doc = self.doc
        self.meshes: dict[str, GlbMesh] = {}
        self.drives: dict[str, tuple[list, dict]] = {}
        self._image_dir = image_dir
        nodes = doc.get("nodes", [])
        roots = doc["scenes"][doc.get("scene", 0)]["nodes"]
        self.scene = Scene(roots=[self._node(nodes, i) for i in roots], title=doc["scenes"][0].get("name"))
        self.animations = doc.get("animations", [])

    def _node(self, nodes: list, i: int):
        n = nodes[i]
        if "mesh" in n:
            shapes = self._shapes(n["mesh"], n.get("name"))
            if len(shapes) == 1 and not n.get("children") and not ({"matrix", "translation", "rotation", "scale"} & set(n)):
                return shapes[0]                         # HeadForge's own mesh nodes
        else:
            shapes = []
        t = Transform(n.get("name") if not shapes else None)
        if "matrix" in n:
            m = np.array(n["matrix"], dtype=np.float64).reshape(4, 4).T
            t.translation = m[:3, 3] / MM
            sc = np.linalg.norm(m[:3, :3], axis=0)
            t.rotation, t.scale = matrix_axis_angle(m[:3, :3] / sc), sc
        else:
            t.translation = np.array(n.get("translation", [0, 0, 0]), dtype=np.float64) / MM
            t.rotation = quaternion_axis_angle(n.get("rotation", [0, 0, 0, 1]))
            t.scale = np.array(n.get("scale", [1, 1, 1]), dtype=np.float64)
        hf = n.get("extras", {}).get("headforge", {})
        if "drives" in hf and t.name:
            self.drives[t.name] = (hf["drives"], hf["vrml"])
        t.children = shapes + [self._node(nodes, c) for c in n.get("children", [])]
        return t

    def _shapes(self, index: int, node_name: str | None) -> list[Shape]:
        """One Shape per triangle primitive of mesh ``index`` (other modes are skipped)."""
        mesh = self.doc["meshes"][index]
        out = []
        for k, prim in enumerate(mesh["primitives"]):
            if prim.get("mode", 4) != 4:
                continue
            base = mesh.get("name") or f"mesh{index}"
            ifs, app = self._mesh(mesh, prim, base if k == 0 else f"{base}_{k}")
            out.append(Shape(None if node_name in (None, ifs.name) else node_name, ifs, app))
        return out

    def _mesh(self, mesh: dict, prim: dict, name: str) -> tuple[IndexedFaceSet, Appearance | None]:
        doc, binary = self.doc, self.binary
        attrs = prim["attributes"]
        pos = read_accessor(doc, binary, attrs["POSITION"]) / MM
        hf = mesh.get("extras", {}).get("headforge", {})
        n = int(hf.get("pointCount", len(pos)))
        pv = (read_accessor(doc, binary, attrs["_POINT"]).astype(np.int64) if "_POINT" in attrs
              else np.arange(len(pos)))
        tri = (read_accessor(doc, binary, prim["indices"]).astype(np.int64).reshape(-1, 3)
               if "indices" in prim else np.arange(len(pos)).reshape(-1, 3))
        uv = read_accessor(doc, binary, attrs["TEXCOORD_0"]) if "TEXCOORD_0" in attrs else None
        colors = read_accessor(doc, binary, attrs["COLOR_0"])[:n, :3] if "COLOR_0" in attrs else None
        ifs = IndexedFaceSet(name, pos[:n], np.full(len(tri), 3), pv[tri].reshape(-1),
                             tex_points=None if uv is None else np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1),
                             tex_index=None if uv is None else tri.reshape(-1), colors=colors)
        targets = np.array([read_accessor(doc, binary, t["POSITION"])[:n] / MM
                            for t in prim.get("targets", [])]).reshape(-1, n, 3)
        extras = mesh.get("extras", {})
        self.meshes[ifs.name] = GlbMesh(ifs, targets, list(extras.get("targetNames", [])),
                                        list(hf.get("targets", [])))
        app = self._appearance(prim.get("material"))
        if app is not None:
            ifs.solid = not doc["materials"][prim["material"]].get("doubleSided", False)
        return ifs, app

    def _appearance(self, index: int | None) -> Appearance | None:
        if index is None:
            return None
        mat = self.doc["materials"][index]
        pbr = mat.get("pbrMetallicRoughness", {})
        color = pbr.get("baseColorFactor", [1, 1, 1, 1])
        app = Appearance(diffuse_color=tuple(float(c) for c in linear_to_srgb(color[:3])),
                         transparency=1.0 - color[3], shininess=1.0 - pbr.get("roughnessFactor", 1.0),
                         emissive_color=tuple(float(c) for c in linear_to_srgb(mat.get("emissiveFactor", [0, 0, 0]))))
        tex = pbr.get("baseColorTexture")
        if tex is not None and self._image_dir is not None:
            img = self.doc["images"][self.doc["textures"][tex["index"]]["source"]]
            ext = ".jpg" if img.get("mimeType") == "image/jpeg" else ".png"
            name = f"image{self.doc['textures'][tex['index']]['source']}{ext}"
            out = Path(self._image_dir) / name
            if not out.exists():
                out.write_bytes(view_bytes(self.doc, self.binary, img["bufferView"]))
            app.texture_url = str(out.resolve())
        return app

    # -- a player ----------------------------------------------------------------------
    def weights(self, mesh: str, values) -> np.ndarray:
        """(n_records,) weights of ``mesh``'s ADT targets for FAP values (from extras only)."""
        fv = as_fap_values(values)
        recs = self.meshes[mesh].records
        out = np.zeros(len(recs))
        for i, r in enumerate(recs):
            v = _amplitude(r, fv)
            key = _param(r)
            outer = not any(_param(o) == key and o["start"] == r["end"] for o in recs)
            w = (v - r["start"]) / (r["end"] - r["start"])
            out[i] = max(w, 0.0) if outer else min(max(w, 0.0), 1.0)
        return out

    def pose(self, values=None) -> Scene:
        """The scene posed by FAP values: target weights and node drives as an engine plays them."""
        fv = FAPValues() if values is None else as_fap_values(values)
        out = self.scene.copy()
        names = out.names()
        for name, m in self.meshes.items():
            w = self.weights(name, fv)
            if len(w):
                names[name].points = m.ifs.points + np.tensordot(w, m.targets[:len(w)], axes=1)
        for node, (drives, vrml) in self.drives.items():
            _drive(names[node], drives, vrml, fv)
        return out


def _param(r: dict):
    return ("fap", r["fap"]) if "fap" in r else ("viseme", r["viseme"]) if "viseme" in r else ("expression", r["expression"])


def _amplitude(r: dict, fv: FAPValues) -> float:
    if "fap" in r:
        return float(fv.low[int(r["fap"]) - 1])
    if "viseme" in r:
        sel = viseme_number(r["viseme"])
        s1, s2, blend = fv.viseme
        return blend * (s1 == sel) + (_INTENSITY_MAX - blend) * (s2 == sel)
    sel = expression_number(r["expression"])
    e1, i1, e2, i2 = fv.expression
    return i1 * (e1 == sel) + i2 * (e2 == sel)


def _drive(t: Transform, drives: list, vrml: dict, fv: FAPValues) -> None:
    """Set a glTF-style Transform (no centre) to its driven TRS for ``fv``."""
    rot = axis_angle_matrix(np.array(vrml["rotation"][:3]), vrml["rotation"][3])
    trans = np.array(vrml["translation"], dtype=np.float64)
    scale = np.array(vrml["scale"], dtype=np.float64)
    for d in drives:
        v = _amplitude(d, fv)
        if d["field"] == "rotation":
            rot = rot @ axis_angle_matrix(np.array(d["axis"]), v * d["perUnit"])
        elif d["field"] == "translation":
            trans = trans + v * d["perUnit"] * np.array(d["direction"])
        else:
            scale = scale + v * d["perUnit"] * np.array(d["direction"])
    c = np.array(vrml["center"], dtype=np.float64)
    t.translation = (trans + c - rot @ (scale * c)) / MM
    t.rotation, t.scale = matrix_axis_angle(rot), scale


def read(path, *, image_dir=None) -> GlbModel:
    """A .glb as a :class:`GlbModel`; embedded images are written to ``image_dir`` (and the
    Appearances point at them) when given.  InputError naming the file otherwise."""
    return GlbModel(Path(path), None if image_dir is None else Path(image_dir))


def read_scene(path, *, image_dir=None) -> Scene:
    """The neutral Scene of a .glb (see :func:`read`)."""
    return read(path, image_dir=image_dir).scene
