"""The reader behind :func:`headmodel.fdt.parse_fdt`: FDP / FaceDefTables nodes on the VRML
lexer of ``headmodel.formats``; the faceSceneGraph itself goes to the VRML 97 reader."""

from __future__ import annotations

import re

import numpy as np

from headmodel.adt import (ADT, HEADER as ADT_HEADER, MeshTable, ParameterTable, TransformTable,
                           parse as parse_adt, validate)
from headmodel.errors import InputError
from headmodel.faps import EXPRESSIONS, N_FAPS, VISEMES
from headmodel._fdt_names import FIELD_NAMES, INFO_NODE, VRML_HEADER
from headmodel.formats._vrml_lexer import Lexer
from headmodel.scenegraph import Scene, Transform
from headmodel.formats import vrml97

__all__ = ["FDTReader"]


def _borders_problem(b: np.ndarray) -> str | None:
    if len(b) < 2:
        return "needs at least two intervalBorders"
    if np.count_nonzero(b == 0) != 1:
        return f"intervalBorders need exactly one 0 (found {np.count_nonzero(b == 0)})"
    if np.any(np.diff(b) <= 0):
        return "intervalBorders must be strictly increasing"
    return None


class FDTReader:
    def __init__(self, text: str, path):
        if not text.startswith(VRML_HEADER):
            raise InputError(f"expected the header {VRML_HEADER!r} on the first line", path=path, line=1)
        self.text, self.path = text, path
        self.lx = Lexer(text, path, len(VRML_HEADER))
        self.info: list[str] | None = None
        self.info_pos = 0
        self.graph: tuple[int, int] | None = None
        self.tables: list[dict] = []
        self.fdp_pos: int | None = None

    # -- syntax ------------------------------------------------------------------------
    def error(self, message: str, pos: int) -> InputError:
        return self.lx.error(message, pos)

    def run(self) -> tuple[Scene, ADT]:
        lx = self.lx
        while (tok := lx.peek()).kind != "eof":
            lx.next()
            if tok.text == "PROTO":
                lx.expect_id("a PROTO name")
                for bracket in ("[", "{"):
                    if lx.peek().kind != bracket:
                        raise self.error(f"expected {bracket!r} in the PROTO declaration", lx.peek().pos)
                    lx.skip_block()
            elif tok.text == "DEF":
                name = lx.expect_id("a DEF name")
                self.world_info(name, lx.expect("id", "WorldInfo"))
            elif tok.text == "WorldInfo":
                self.world_info(None, tok)
            elif tok.text == "FDP" and self.fdp_pos is None:
                self.fdp_pos = tok.pos
                self.fdp()
            else:
                raise self.error(f"expected PROTO, WorldInfo or one FDP node, found {lx.found(tok)}", tok.pos)
        return self.build()

    def fields(self, node: str, handlers: dict) -> None:
        """``{ field value ... }`` with one handler per field name."""
        self.lx.expect("{", f"'{{' after {node}")
        while (tok := self.lx.next()).kind != "}":
            handler = handlers.get(tok.text) if tok.kind == "id" else None
            if handler is None:
                raise self.error(f"unexpected {self.lx.found(tok)} in {node} (fields: {', '.join(handlers)})",
                                 tok.pos)
            handler()

    def nodes(self, one) -> None:
        """An MFNode value: ``[ node ... ]`` or a single node."""
        if self.lx.peek().kind != "[":
            return one()
        self.lx.next()
        while self.lx.peek().kind != "]":
            one()
        self.lx.next()

    def string(self) -> str:
        tok = self.lx.expect("str", "a string")
        return re.sub(r"\\(.)", r"\1", tok.text[1:-1], flags=re.S)

    def world_info(self, name: str | None, tok) -> None:
        if tok.text != "WorldInfo":
            raise self.error(f"expected WorldInfo after DEF {name}, found {self.lx.found(tok)}", tok.pos)
        info: list[str] = []

        def read_info():
            self.info_pos = self.lx.peek().pos
            if self.lx.peek().kind != "[":
                info.append(self.string())
                return
            self.lx.next()
            while self.lx.peek().kind != "]":
                info.append(self.string())
            self.lx.next()

        self.fields("WorldInfo", {"title": self.string, "info": read_info})
        if name == INFO_NODE:
            self.info = info

    def sf_node_skip(self) -> None:
        if self.lx.peek().text == "NULL":
            self.lx.next()
            return
        if self.lx.peek().text == "DEF":
            self.lx.next()
            self.lx.expect_id("a DEF name")
        self.lx.expect_id("a node")
        self.lx.skip_block()

    def fdp(self) -> None:
        def graph():
            tok = self.lx.peek()
            if tok.kind != "[":
                raise self.error(f"expected '[' after faceSceneGraph, found {self.lx.found(tok)}", tok.pos)
            self.lx.skip_block()
            self.graph = (tok.pos + 1, self.lx.pos - 1)

        def ortho():
            self.lx.expect("id", "TRUE or FALSE")

        self.fields("FDP", {"featurePointsCoord": self.sf_node_skip, "textureCoord": self.sf_node_skip,
                            "faceSceneGraph": graph, "faceDefTables": lambda: self.nodes(self.face_def_tables),
                            "useOrthoTexture": ortho})

    def use(self) -> str:
        tok = self.lx.next()
        if tok.text != "USE":
            raise self.error("faceSceneGraphNode must be 'USE name' of a node in faceSceneGraph", tok.pos)
        return self.lx.expect_id("a DEF name after USE")

    def face_def_tables(self) -> None:
        tok = self.lx.expect("id", "FaceDefTables")
        if tok.text != "FaceDefTables":
            raise self.error(f"expected FaceDefTables, found {self.lx.found(tok)}", tok.pos)
        t = {"pos": tok.pos, "fapID": 1, "highLevelSelect": 1, "meshes": [], "transforms": []}

        def integer(key):
            return lambda: t.__setitem__(key, self.lx.number(True, key))

        self.fields("FaceDefTables", {"fapID": integer("fapID"), "highLevelSelect": integer("highLevelSelect"),
                                      "faceDefMesh": lambda: self.nodes(lambda: self.face_def(t, "FaceDefMesh")),
                                      "faceDefTransform": lambda: self.nodes(
                                          lambda: self.face_def(t, "FaceDefTransform"))})
        self.tables.append(t)

    def face_def(self, table: dict, kind: str) -> None:
        tok = self.lx.expect("id", kind)
        if tok.text != kind:
            raise self.error(f"expected {kind}, found {self.lx.found(tok)}", tok.pos)
        lx = self.lx
        d = {"pos": tok.pos, "node": None, "intervalBorders": np.zeros(0, np.int64),
             "coordIndex": np.zeros(0, np.int64), "displacements": np.zeros((0, 3)), "fieldId": 1,
             "rotationDef": np.array([0, 0, 1, 0.0]), "scaleDef": np.ones(3), "translationDef": np.zeros(3)}

        def setter(key, fn):
            return lambda: d.__setitem__(key, fn(key))

        mf_int = lambda key: lx.numbers(1, True, key)  # noqa: E731
        sf = lambda n: lambda key: np.array([lx.number(False, key) for _ in range(n)])  # noqa: E731
        handlers = {"faceSceneGraphNode": setter("node", lambda key: self.use())}
        if kind == "FaceDefMesh":
            handlers.update(intervalBorders=setter("intervalBorders", mf_int), coordIndex=setter("coordIndex", mf_int),
                            displacements=setter("displacements", lambda key: lx.numbers(3, False, key)))
        else:
            handlers.update(fieldId=setter("fieldId", lambda key: lx.number(True, key)),
                            rotationDef=setter("rotationDef", sf(4)), scaleDef=setter("scaleDef", sf(3)),
                            translationDef=setter("translationDef", sf(3)))
        self.fields(kind, handlers)
        if d["node"] is None:
            raise self.error(f"{kind} without faceSceneGraphNode", tok.pos)
        table["meshes" if kind == "FaceDefMesh" else "transforms"].append(d)

    # -- meaning ---------------------------------------------------------------------------
    def build(self) -> tuple[Scene, ADT]:
        if self.fdp_pos is None or self.graph is None:
            raise InputError("no FDP node with a faceSceneGraph", path=self.path)
        if self.info is None:
            raise InputError(f"no 'DEF {INFO_NODE} WorldInfo' holding the FAPU line", path=self.path)
        start, end = self.graph
        blank = re.sub(r"[^\n]", " ", self.text[len(VRML_HEADER):start])
        scene = vrml97.parse(VRML_HEADER + blank + self.text[start:end], self.path)
        try:
            head = parse_adt(ADT_HEADER + "\n" + "\n".join(self.info))
        except InputError as e:
            raise self.error(f"{INFO_NODE} info: {e}", self.info_pos) from None
        if head.tables:
            raise self.error(f"{INFO_NODE} info holds MIAP tables (tables belong in FaceDefTables)", self.info_pos)
        names = scene.names()
        tables, seen = [], set()
        for raw in self.tables:
            t = self.table(raw, names)
            if (t.fap, t.name) in seen:
                raise self.error(f"second FaceDefTables for MIAP {t.fap} {t.name}", raw["pos"])
            seen.add((t.fap, t.name))
            tables.append(t)
        adt = ADT(head.fapu, tables, head.temporal)
        validate(adt, scene, self.path)
        return scene, adt

    def table(self, raw: dict, names: dict) -> ParameterTable:
        fap, sel = raw["fapID"], raw["highLevelSelect"]
        if not 1 <= fap <= N_FAPS:
            raise self.error(f"fapID {fap} out of range 1..{N_FAPS}", raw["pos"])
        choices = VISEMES if fap == 1 else EXPRESSIONS
        if fap in (1, 2) and not 1 <= sel < len(choices):
            raise self.error(f"highLevelSelect {sel} is not a {'viseme' if fap == 1 else 'expression'} id "
                             f"(1..{len(choices) - 1})", raw["pos"])
        t = ParameterTable(fap, choices[sel] if fap in (1, 2) else "")
        where = f"FaceDefTables MIAP {t.fap} {t.name}"
        for d in raw["meshes"]:
            t.meshes.append(self.mesh(d, where))
        for d in raw["transforms"]:
            t.transforms.append(self.transform(d, where, names))
        return t

    def mesh(self, d: dict, where: str) -> MeshTable:
        b, v, disp = d["intervalBorders"], d["coordIndex"], d["displacements"]
        problem = _borders_problem(b)
        if problem:
            raise self.error(f"{where}: FaceDefMesh {problem}", d["pos"])
        if len(v) and v.min() < 0:
            raise self.error(f"{where}: FaceDefMesh coordIndex must be >= 0", d["pos"])
        if len(np.unique(v)) != len(v):
            raise self.error(f"{where}: FaceDefMesh lists a vertex twice in coordIndex", d["pos"])
        k = len(b) - 1
        if len(disp) != k * len(v):
            raise self.error(f"{where}: FaceDefMesh holds {len(disp)} displacements, expected "
                             f"{k} intervals x {len(v)} vertices = {k * len(v)}", d["pos"])
        return MeshTable(d["node"], b, v, disp.reshape(len(v), k, 3))

    def transform(self, d: dict, where: str, names: dict) -> TransformTable:
        field = FIELD_NAMES.get(d["fieldId"])
        if field is None:
            raise self.error(f"{where}: fieldId {d['fieldId']} (expected 1 rotation, 2 scale, 3 translation)", d["pos"])
        node = names.get(d["node"])
        if not isinstance(node, Transform):
            raise self.error(f"{where}: {d['node']!r} is not a Transform in faceSceneGraph", d["pos"])
        if field != "rotation":
            return TransformTable(d["node"], field, getattr(node, field), d[field + "Def"])
        axis, per_unit = d["rotationDef"][:3], d["rotationDef"][3]
        if not per_unit or not np.any(axis):
            raise self.error(f"{where}: rotationDef must be a nonzero axis with a nonzero angle rate "
                             "(radians per F * FAPU)", d["pos"])
        n = node.rotation
        if n[3] != 0 and np.linalg.norm(np.cross(axis, n[:3])) > 1e-12 * np.linalg.norm(axis) * np.linalg.norm(n[:3]):
            raise self.error(f"{where}: Transform {d['node']!r} rotation is not about the rotationDef axis",
                             d["pos"])
        angle = n[3] if float(np.dot(axis, n[:3])) >= 0 else -n[3]
        return TransformTable(d["node"], field, np.concatenate([axis, [angle]]),
                              None if per_unit == 1 else np.array([per_unit]))
