"""Recursive-descent reader of the VRML 97 subset a head model needs, into a Scene.

Known nodes are parsed field by field with their VRML 97 types; anything else (other
geometry, lights, viewpoints, Scripts, PROTO instances, ROUTEs) is skipped with a
:class:`VRMLWarning` that names it and its line.  ``USE`` returns the very object its
``DEF`` made: VRML shares the node, and so do we (a USE'd IndexedFaceSet is one object in
two Shapes; a USE'd Coordinate is one points array in two IndexedFaceSets).
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

from headmodel.formats._vrml_lexer import Lexer, Token
from headmodel.formats._vrml_ifs import build_ifs
from headmodel.scenegraph import Appearance, Group, Scene, Shape, Transform

__all__ = ["parse_scene", "MAX_DEPTH"]

MAX_DEPTH = 100  # node nesting; a head has about 6, the guard keeps RecursionError out
MAX_NODES = 1_000_000  # nodes after expanding USE: nested USEs could otherwise make 2**depth

_BBOX = {"bboxCenter": "SFVec3f", "bboxSize": "SFVec3f"}
_GROUPING = {
    "Group": {"children": "MFNode", **_BBOX},
    "Transform": {"children": "MFNode", "center": "SFVec3f", "rotation": "SFRotation", "scale": "SFVec3f",
                  "scaleOrientation": "SFRotation", "translation": "SFVec3f", **_BBOX},
    "Switch": {"choice": "MFNode", "whichChoice": "SFInt32"},
    "Anchor": {"children": "MFNode", "description": "SFString", "parameter": "MFString", "url": "MFString",
               **_BBOX},
    "Collision": {"children": "MFNode", "collide": "SFBool", "proxy": "SFNode", **_BBOX},
    "Billboard": {"children": "MFNode", "axisOfRotation": "SFVec3f", **_BBOX},
}
_NODES = {
    **_GROUPING,
    "Shape": {"appearance": "SFNode", "geometry": "SFNode"},
    "Appearance": {"material": "SFNode", "texture": "SFNode", "textureTransform": "SFNode"},
    "Material": {"ambientIntensity": "SFFloat", "diffuseColor": "SFColor", "emissiveColor": "SFColor",
                 "shininess": "SFFloat", "specularColor": "SFColor", "transparency": "SFFloat"},
    "ImageTexture": {"url": "MFString", "repeatS": "SFBool", "repeatT": "SFBool"},
    "IndexedFaceSet": {"color": "SFNode", "coord": "SFNode", "normal": "SFNode", "texCoord": "SFNode",
                       "ccw": "SFBool", "colorIndex": "MFInt32", "colorPerVertex": "SFBool",
                       "convex": "SFBool", "coordIndex": "MFInt32", "creaseAngle": "SFFloat",
                       "normalIndex": "MFInt32", "normalPerVertex": "SFBool", "solid": "SFBool",
                       "texCoordIndex": "MFInt32"},
    "Coordinate": {"point": "MFVec3f"},
    "TextureCoordinate": {"point": "MFVec2f"},
    "Normal": {"vector": "MFVec3f"},
    "Color": {"color": "MFColor"},
    "WorldInfo": {"info": "MFString", "title": "SFString"},
}
# type -> (arity, integer, multiple)
_NUMERIC = {"SFFloat": (1, False, False), "SFInt32": (1, True, False), "SFTime": (1, False, False),
            "SFVec2f": (2, False, False), "SFVec3f": (3, False, False), "SFColor": (3, False, False),
            "SFRotation": (4, False, False), "MFFloat": (1, False, True), "MFInt32": (1, True, True),
            "MFVec2f": (2, False, True), "MFVec3f": (3, False, True), "MFColor": (3, False, True)}
_SCENE_NODES = (Transform, Group, Shape)
_SKIPPED = object()  # what a DEF of a skipped node stands for
_ESCAPE = re.compile(r"\\(.)", re.S)


class Leaf(NamedTuple):
    """A parsed node that is not a scene-graph node (Material, Coordinate, ...)."""

    type: str
    fields: dict
    pos: int


class _Parser:
    def __init__(self, text: str, path, start: int):
        self.lx = Lexer(text, path, start)
        self.defs: dict[str, object] = {}
        self.protos: set[str] = set()
        self.depth = 0
        self.scene = Scene()
        self.weight: dict[int, int] = {}  # id(grouping node) -> nodes below it, USEs expanded

    # -- statements ------------------------------------------------------------------
    def run(self) -> Scene:
        lx, total = self.lx, 0
        while lx.peek().kind != "eof":
            tok = lx.peek()
            if tok.kind == "id" and self._declaration(tok):
                continue
            node = self.node_statement("a node, PROTO or ROUTE at top level")
            self._adopt(self.scene.roots, node, tok, "top level")
            total += self.weight.get(id(node), 1)
            if total > MAX_NODES:
                raise lx.error(f"the scene expands to more than {MAX_NODES} nodes (USE inside USE'd groups)",
                               tok.pos)
        return self.scene

    def _declaration(self, tok: Token) -> bool:
        """PROTO, EXTERNPROTO or ROUTE at ``tok``: skip it (with a warning); else False."""
        lx = self.lx
        if tok.text == "ROUTE":
            lx.next()
            for what in ("node name", "'.'", "event name", "'TO'", "node name", "'.'", "event name"):
                t = lx.next()
                ok = t.kind == "." if what == "'.'" else t.kind == "id" and (what != "'TO'" or t.text == "TO")
                if not ok:
                    raise lx.error(f"expected {what} in ROUTE, found {lx.found(t)}", t.pos)
            lx.warn("ROUTE skipped (animation is not read)", tok.pos)
            return True
        if tok.text not in ("PROTO", "EXTERNPROTO"):
            return False
        lx.next()
        name = lx.expect_id(f"a name after {tok.text}")
        self._expect_open("[", f"'[' (the interface) after {tok.text} {name}")
        lx.skip_block()
        if tok.text == "PROTO":
            self._expect_open("{", f"'{{' (the body) after the interface of PROTO {name}")
            lx.skip_block()
        elif lx.peek().kind == "[":
            lx.skip_block()
        else:
            lx.expect("str", f"the URL string(s) of EXTERNPROTO {name}")
        self.protos.add(name)
        lx.warn(f"{tok.text} {name} declaration skipped", tok.pos)
        return True

    def _expect_open(self, bracket: str, what: str) -> None:
        tok = self.lx.peek()
        if tok.kind != bracket:
            raise self.lx.error(f"expected {what}, found {self.lx.found(tok)}", tok.pos)

    def _adopt(self, children: list, node, tok: Token, where: str) -> None:
        """Append a parsed node to a children list, dropping what cannot live there."""
        if isinstance(node, _SCENE_NODES):
            children.append(node)
        elif isinstance(node, Leaf) and node.type == "WorldInfo":
            if self.scene.title is None and "title" in node.fields:
                self.scene.title = node.fields["title"]
            self.scene.info.extend(node.fields.get("info", []))
        elif isinstance(node, Leaf):
            self.lx.warn(f"{node.type} node at {where} ignored (not a grouping node or Shape)", tok.pos)

    # -- nodes -----------------------------------------------------------------------
    def node_statement(self, what: str):
        """DEF name node | USE name | node; returns the built object, None for NULL."""
        lx = self.lx
        tok = lx.next()
        if tok.kind != "id":
            raise lx.error(f"expected {what}, found {lx.found(tok)}", tok.pos)
        if tok.text == "NULL":
            return None
        if tok.text == "USE":
            name = lx.expect_id("a node name after USE")
            if name not in self.defs:
                raise lx.error(f"USE {name}: no node DEF {name} before this point", tok.pos)
            node = self.defs[name]
            return None if node is _SKIPPED else node
        name = None
        if tok.text == "DEF":
            name = lx.expect_id("a node name after DEF")
            tok = lx.expect("id", f"a node type after DEF {name}")
        node = self.node(tok)
        if name is not None:
            if hasattr(node, "name"):
                node.name = name
            self.defs[name] = _SKIPPED if node is None else node
        return node

    def node(self, tok: Token):
        """The body of a node of type ``tok`` (its '{' is next)."""
        lx = self.lx
        ntype = tok.text
        self._expect_open("{", f"'{{' after node type {ntype}")
        spec = _NODES.get(ntype)
        if spec is None:
            lx.skip_block()
            kind = "instance of PROTO" if ntype in self.protos else "unknown node"
            lx.warn(f"{kind} {ntype} skipped", tok.pos)
            return None
        if self.depth >= MAX_DEPTH:
            raise lx.error(f"nodes nested deeper than {MAX_DEPTH} levels", tok.pos)
        self.depth += 1
        lx.next()
        fields: dict = {}
        while True:
            ftok = lx.peek()
            if ftok.kind == "}":
                lx.next()
                break
            if ftok.kind != "id":
                raise lx.error(f"expected a field of {ntype} or '}}', found {lx.found(ftok)}", ftok.pos)
            if self._declaration(ftok):
                continue
            lx.next()
            ftype = spec.get(ftok.text)
            if ftype is None:
                lx.warn(f"unknown field {ftok.text} of {ntype} skipped", ftok.pos)
                self._skip_value()
            else:
                fields[ftok.text] = (self.value(ftype, f"{ftok.text} of {ntype}"), ftok.pos)
        self.depth -= 1
        return self._build(ntype, fields, tok.pos)

    def _skip_value(self) -> None:
        lx = self.lx
        tok = lx.peek()
        if tok.kind == "[":
            lx.skip_block()
        elif tok.kind in ("str", "num"):
            while lx.peek().kind == tok.kind:
                lx.next()
        elif tok.kind == "id" and tok.text in ("TRUE", "FALSE", "NULL"):
            lx.next()
        elif tok.kind == "id" and tok.text == "IS":
            lx.next()
            lx.expect_id("a field name after IS")
        else:
            self.node_statement("a field value")

    # -- field values ------------------------------------------------------------------
    def value(self, ftype: str, what: str):
        lx = self.lx
        if ftype == "SFNode":
            return self.node_statement(f"a node or NULL for {what}")
        if ftype == "MFNode":
            return self._mfnode(what)
        if ftype == "SFBool":
            tok = lx.next()
            if tok.text not in ("TRUE", "FALSE") or tok.kind != "id":
                raise lx.error(f"expected TRUE or FALSE for {what}, found {lx.found(tok)}", tok.pos)
            return tok.text == "TRUE"
        if ftype == "SFString":
            return self._string(what)
        if ftype == "MFString":
            if lx.peek().kind != "[":
                return [self._string(what)]
            lx.next()
            out = []
            while lx.peek().kind != "]":
                out.append(self._string(f"a string or ']' in {what}"))
            lx.next()
            return out
        arity, integer, multiple = _NUMERIC[ftype]
        if multiple:
            return lx.numbers(arity, integer, what)
        vals = [lx.number(integer, f"a number for {what}") for _ in range(arity)]
        return vals[0] if arity == 1 else np.array(vals, dtype=np.float64)

    def _string(self, what: str) -> str:
        tok = self.lx.next()
        if tok.kind != "str":
            raise self.lx.error(f"expected a string for {what}, found {self.lx.found(tok)}", tok.pos)
        return _ESCAPE.sub(r"\1", tok.text[1:-1])

    def _mfnode(self, what: str) -> list:
        lx = self.lx
        if lx.peek().kind != "[":
            return [(lx.peek(), self.node_statement(f"a node or '[' for {what}"))]
        lx.next()
        out = []
        while lx.peek().kind != "]":
            tok = lx.peek()
            if tok.kind == "id" and self._declaration(tok):
                continue
            out.append((tok, self.node_statement(f"a node or ']' in {what}")))
        lx.next()
        return out

    # -- building ----------------------------------------------------------------------
    def _build(self, ntype: str, fields: dict, pos: int):
        get = {k: v for k, (v, _) in fields.items()}
        if ntype in _GROUPING:
            key = "choice" if ntype == "Switch" else "children"
            children: list = []
            for tok, child in get.get(key, []):
                self._adopt(children, child, tok, f"children of {ntype}")
            self._count(children, pos)
            if ntype != "Transform":
                node = Group(None, children)
            else:
                node = Transform(None, children, **{k: get[f] for k, f in _TRANSFORM_FIELDS if f in get})
            self.weight[id(node)] = 1 + sum(self.weight.get(id(c), 1) for c in children)
            return node
        if ntype == "Shape":
            return self._shape(get, fields, pos)
        if ntype == "Appearance":
            return self._appearance(get, fields)
        if ntype == "IndexedFaceSet":
            return build_ifs(get, fields, self._leaf, self.lx, pos)
        return Leaf(ntype, get, pos)

    def _count(self, children: list, pos: int) -> None:
        if 1 + sum(self.weight.get(id(c), 1) for c in children) > MAX_NODES:
            raise self.lx.error(f"the scene expands to more than {MAX_NODES} nodes (USE inside USE'd groups)",
                                pos)

    def _leaf(self, fields: dict, key: str, want: tuple[str, ...], owner: str):
        """The Leaf in field ``key`` (None if absent or NULL); error if it has the wrong type."""
        if key not in fields:
            return None
        node, pos = fields[key]
        if node is None:
            return None
        if not isinstance(node, Leaf) or node.type not in want:
            found = node.type if isinstance(node, Leaf) else type(node).__name__
            raise self.lx.error(f"{key} of {owner} must be a {' or '.join(want)} node, found {found}", pos)
        return node

    def _shape(self, get: dict, fields: dict, pos: int):
        geom = get.get("geometry")
        if geom is None:
            self.lx.warn("Shape without IndexedFaceSet geometry skipped", pos)
            return None
        if not hasattr(geom, "face_sizes"):
            found = geom.type if isinstance(geom, Leaf) else type(geom).__name__
            raise self.lx.error(f"geometry of Shape must be a geometry node, found {found}", fields["geometry"][1])
        app = get.get("appearance")
        if app is not None and not isinstance(app, Appearance):
            found = app.type if isinstance(app, Leaf) else type(app).__name__
            raise self.lx.error(f"appearance of Shape must be an Appearance node, found {found}",
                                fields["appearance"][1])
        return Shape(None, geom, app)

    def _appearance(self, get: dict, fields: dict) -> Appearance:
        app = Appearance()
        mat = self._leaf(fields, "material", ("Material",), "Appearance")
        if mat is not None:
            for attr, key in _MATERIAL_FIELDS:
                if key in mat.fields:
                    v = mat.fields[key]
                    setattr(app, attr, tuple(float(x) for x in v) if np.ndim(v) else float(v))
        tex = self._leaf(fields, "texture", ("ImageTexture",), "Appearance")
        if tex is not None and tex.fields.get("url"):
            app.texture_url = tex.fields["url"][0]
        return app


_TRANSFORM_FIELDS = (("translation", "translation"), ("rotation", "rotation"), ("scale", "scale"),
                     ("center", "center"), ("scale_orientation", "scaleOrientation"))
_MATERIAL_FIELDS = (("diffuse_color", "diffuseColor"), ("specular_color", "specularColor"),
                    ("emissive_color", "emissiveColor"), ("ambient_intensity", "ambientIntensity"),
                    ("shininess", "shininess"), ("transparency", "transparency"))


def parse_scene(text: str, path=None, start: int = 0) -> Scene:
    """Parse the statements of ``text`` from offset ``start`` (just after the header)."""
    return _Parser(text, path, start).run()
