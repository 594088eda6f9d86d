"""Text of a Scene in the plain VRML 97 subset the project emits.

Arrays are formatted in one ``%`` operation over the whole array, not per vertex.  By default
every float is written with ``repr`` (the shortest text that parses back to the same float),
so write -> read is exact; ``digits`` trades that for a smaller file.
"""

from __future__ import annotations

import re

import numpy as np

from headmodel.errors import InputError
from headmodel.formats._text import float_format, rows
from headmodel.scenegraph import Appearance, Group, IndexedFaceSet, Scene, Shape, Transform

__all__ = ["scene_text", "check_name"]

_ID = re.compile(r"[^\x00-\x20\"#',.\[\]\\{}\x7f0-9+\-][^\x00-\x20\"#',.\[\]\\{}\x7f]*")
_RESERVED = {"DEF", "USE", "PROTO", "EXTERNPROTO", "ROUTE", "TO", "IS", "NULL", "TRUE", "FALSE",
             "eventIn", "eventOut", "field", "exposedField"}
_DEFAULT_ROTATION = (0.0, 0.0, 1.0, 0.0)
_TRANSFORM_FIELDS = (("translation", "translation", (0.0, 0.0, 0.0)), ("rotation", "rotation", _DEFAULT_ROTATION),
                     ("scale", "scale", (1.0, 1.0, 1.0)),
                     ("scaleOrientation", "scale_orientation", _DEFAULT_ROTATION),
                     ("center", "center", (0.0, 0.0, 0.0)))
_MATERIAL = Appearance()
_MATERIAL_FIELDS = (("diffuseColor", "diffuse_color"), ("specularColor", "specular_color"),
                    ("emissiveColor", "emissive_color"), ("ambientIntensity", "ambient_intensity"),
                    ("shininess", "shininess"), ("transparency", "transparency"))
_STEP = "  "


def check_name(name: str, path=None) -> str:
    """``name`` if it is a valid VRML 97 DEF name, else InputError saying why."""
    if not isinstance(name, str) or _ID.fullmatch(name) is None or name in _RESERVED:
        raise InputError(f"cannot write DEF name {name!r}: a VRML name must not start with a digit, '+' "
                         "or '-', nor contain spaces or any of \" # ' , . [ ] \\ { }, nor be a keyword",
                         path=path)
    return name


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


class _Writer:
    def __init__(self, digits: int | None, path):
        self.fmt = float_format(digits)
        self.path = path
        self.out: list[str] = []
        self.written: set[int] = set()

    def num(self, x) -> str:
        s = self.fmt % float(x)
        return s[:-2] if s.endswith(".0") else s

    def vec(self, v) -> str:
        return " ".join(self.num(x) for x in np.asarray(v, dtype=np.float64).ravel())

    def floats(self, a: np.ndarray, ind: str, what: str) -> str:
        """(n, k) float array -> one line per row, ``x y z,``."""
        return rows(np.asarray(a, dtype=np.float64), ind, ",\n", self.fmt, what)

    @staticmethod
    def polygons(sizes: np.ndarray, index: np.ndarray, ind: str) -> str:
        """Polygons as ``a b c d -1`` lines."""
        if len(sizes) == 0:
            return ""
        out = np.full(len(index) + len(sizes), -1, dtype=np.int64)
        mask = np.ones(len(out), dtype=bool)
        mask[np.cumsum(sizes + 1) - 1] = False
        out[mask] = index
        return ind + " ".join(map(str, out.tolist())).replace(" -1 ", " -1\n" + ind) + "\n"

    # -- nodes ---------------------------------------------------------------------------
    def header(self, node, ntype: str, ind: str, prefix: str = "") -> bool:
        """Write ``[prefix] DEF name Type {`` or ``USE name``; True if the body must follow."""
        name = getattr(node, "name", None)
        if name and id(node) in self.written:
            self.out.append(f"{ind}{prefix}USE {name}\n")
            return False
        head = f"{ind}{prefix}"
        if name:
            self.written.add(id(node))
            head += f"DEF {check_name(name, self.path)} "
        self.out.append(f"{head}{ntype} {{\n")
        return True

    def node(self, node, ind: str) -> None:
        if isinstance(node, Shape):
            self.shape(node, ind)
        elif isinstance(node, (Transform, Group)):
            ntype = "Transform" if isinstance(node, Transform) else "Group"
            if not self.header(node, ntype, ind):
                return
            inner = ind + _STEP
            if isinstance(node, Transform):
                for vrml, attr, default in _TRANSFORM_FIELDS:
                    v = getattr(node, attr)
                    if not np.array_equal(v, default):
                        self.out.append(f"{inner}{vrml} {self.vec(v)}\n")
            self.out.append(f"{inner}children [\n")
            for child in node.children:
                self.node(child, inner + _STEP)
            self.out.append(f"{inner}]\n{ind}}}\n")
        else:
            raise TypeError(f"cannot write a {type(node).__name__} as a VRML node")

    def shape(self, shape: Shape, ind: str) -> None:
        if not self.header(shape, "Shape", ind):
            return
        inner = ind + _STEP
        if shape.appearance is not None:
            self.appearance(shape.appearance, inner)
        self.ifs(shape.geometry, inner)
        self.out.append(f"{ind}}}\n")

    def appearance(self, app: Appearance, ind: str) -> None:
        i2, i3 = ind + _STEP, ind + 2 * _STEP
        self.out.append(f"{ind}appearance Appearance {{\n{i2}material Material {{\n")
        for vrml, attr in _MATERIAL_FIELDS:
            v = getattr(app, attr)
            if not np.array_equal(v, getattr(_MATERIAL, attr)):
                self.out.append(f"{i3}{vrml} {self.vec(v)}\n")
        self.out.append(f"{i2}}}\n")
        if app.texture_url:
            self.out.append(f"{i2}texture ImageTexture {{ url {_string(app.texture_url)} }}\n")
        self.out.append(f"{ind}}}\n")

    def ifs(self, g: IndexedFaceSet, ind: str) -> None:
        _check_ifs(g)
        if not self.header(g, "IndexedFaceSet", ind, prefix="geometry "):
            return
        i2, i3 = ind + _STEP, ind + 2 * _STEP
        what = f"IndexedFaceSet {g.name or ''}".strip()
        w = self.out.append
        w(f"{i2}solid {'TRUE' if g.solid else 'FALSE'}\n{i2}creaseAngle {self.num(g.crease_angle)}\n")
        if not g.ccw:
            w(f"{i2}ccw FALSE\n")
        w(f"{i2}coord Coordinate {{ point [\n{self.floats(g.points, i3, what)}{i2}] }}\n")
        w(f"{i2}coordIndex [\n{self.polygons(g.face_sizes, g.face_index, i3)}{i2}]\n")
        if g.tex_points is not None:
            w(f"{i2}texCoord TextureCoordinate {{ point [\n{self.floats(g.tex_points, i3, what)}{i2}] }}\n")
            if g.tex_index is not None:
                w(f"{i2}texCoordIndex [\n{self.polygons(g.face_sizes, g.tex_index, i3)}{i2}]\n")
        if g.colors is not None:
            w(f"{i2}color Color {{ color [\n{self.floats(g.colors, i3, what)}{i2}] }}\n")
        w(f"{ind}}}\n")


def _check_ifs(g: IndexedFaceSet) -> None:
    """Refuse an inconsistent in-memory mesh rather than write a file no reader accepts."""
    name = g.name or "(unnamed)"
    if int(g.face_sizes.sum()) != len(g.face_index) or (len(g.face_sizes) and g.face_sizes.min() < 3):
        raise ValueError(f"IndexedFaceSet {name}: face_sizes (each >= 3) must sum to len(face_index)")
    if len(g.face_index) and (g.face_index.min() < 0 or g.face_index.max() >= len(g.points)):
        raise ValueError(f"IndexedFaceSet {name}: face_index out of range of its {len(g.points)} points")
    if g.tex_index is not None:
        nt = 0 if g.tex_points is None else len(g.tex_points)
        if len(g.tex_index) != len(g.face_index) or (len(g.tex_index) and
                                                     (g.tex_index.min() < 0 or g.tex_index.max() >= nt)):
            raise ValueError(f"IndexedFaceSet {name}: tex_index must match face_index and index tex_points")
    if g.colors is not None and len(g.colors) != len(g.points):
        raise ValueError(f"IndexedFaceSet {name}: colors must be (V, 3) like points")


def scene_text(scene: Scene, extra_text: str | None = None, digits: int | None = None, path=None) -> str:
    """The whole file: header, WorldInfo (if any), the root nodes, then ``extra_text``."""
    w = _Writer(digits, path)
    w.out.append("#VRML V2.0 utf8\n\n")
    if scene.title or scene.info:
        w.out.append("WorldInfo {\n")
        if scene.title:
            w.out.append(f"{_STEP}title {_string(scene.title)}\n")
        if scene.info:
            w.out.append(f"{_STEP}info [ {' '.join(_string(s) for s in scene.info)} ]\n")
        w.out.append("}\n\n")
    for root in scene.roots:
        w.node(root, "")
    if extra_text:
        w.out.append("\n" + extra_text + ("" if extra_text.endswith("\n") else "\n"))
    return "".join(w.out)
