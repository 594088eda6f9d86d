"""The line parser behind :func:`headmodel.adt.parse` (grammar: the headmodel.adt docstring).

A small state machine: the current table, and at most one open block (mesh, transform or
temporal) that is closed, checked and stored when the next statement starts another.
"""

from __future__ import annotations

import math
import re

import numpy as np

from headmodel.adt_tables import (ADT, FIELDS, HEADER, MeshTable, ParameterTable, TemporalBlock,
                                  TransformTable, canonical_name)
from headmodel.errors import InputError
from headmodel.faps import FAPU_NAMES, N_FAPS

__all__ = ["parse_text"]

_INT = re.compile(r"[+-]?[0-9]+\Z")
_UINT = re.compile(r"[0-9]+\Z")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_REMARK = re.compile(r"\([^()]*\)")
_INT32 = 2 ** 31
_STATEMENTS = ("MIAP, FAPU, TEMPORAL, IndexedFaceSet:, Transform:, interval borders:, "
               "displacements:, vertex, neutral value: or direction:")


class _Mesh:
    def __init__(self, node: str, line: int):
        self.node, self.line = node, line
        self.borders: np.ndarray | None = None
        self.started = False          # 'displacements:' seen
        self.vertices: list[int] = []
        self.rows: list[list[float]] = []
        self.lines: list[int] = []


class _Transform:
    def __init__(self, node: str, field: str, line: int):
        self.node, self.field, self.line = node, field, line
        self.neutral: list[float] | None = None
        self.direction: list[float] | None = None


class _Temporal:
    def __init__(self, kind: str, name: str, line: int):
        self.kind, self.name, self.line = kind, name, line
        self.fields: list[tuple[str, list[str]]] = []


class _Parser:
    def __init__(self, path):
        self.path = path
        self.fapu: dict[str, float] | None = None
        self.tables: list[ParameterTable] = []
        self.table_lines: dict[tuple[int, str], int] = {}
        self.temporal: list[TemporalBlock] = []
        self.table: ParameterTable | None = None
        self.block = None

    def error(self, line: int | None, message: str) -> InputError:
        return InputError(message, path=self.path, line=line)

    def floats(self, tokens: list[str], line: int, what: str) -> list[float]:
        try:
            vals = [float(t) for t in tokens]
        except ValueError:
            bad = next(t for t in tokens if not _is_float(t))
            raise self.error(line, f"{what}: expected a number, got {bad!r}") from None
        if not all(map(math.isfinite, vals)):
            raise self.error(line, f"{what}: numbers must be finite")
        return vals

    # -- statements --------------------------------------------------------------------
    def statement(self, no: int, s: str) -> None:
        parts = s.split()
        word = parts[0].lower()
        if word == "vertex":
            return self.vertex(no, parts)
        if word == "miap":
            return self.miap(no, parts[1:])
        if word == "fapu":
            return self.fapu_line(no, parts[1:])
        if word == "temporal":
            return self.temporal_start(no, parts[1:])
        if ":" not in s:
            raise self.error(no, f"unknown statement {parts[0]!r} (expected {_STATEMENTS})")
        raw_key, rest = s.split(":", 1)
        key, tokens = " ".join(raw_key.lower().split()), rest.split()
        if isinstance(self.block, _Temporal) and key not in ("indexedfaceset", "transform"):
            return self.temporal_field(no, raw_key.strip(), tokens)
        handler = {"indexedfaceset": self.mesh_start, "transform": self.transform_start,
                   "interval borders": self.borders, "displacements": self.displacements,
                   "neutral value": self.neutral, "direction": self.direction}.get(key)
        if handler is None:
            raise self.error(no, f"unknown statement {key + ':'!r} (expected {_STATEMENTS})")
        handler(no, tokens)

    def miap(self, no: int, tokens: list[str]) -> None:
        self.close()
        if not 1 <= len(tokens) <= 2:
            raise self.error(no, "expected 'MIAP n name' (FAP number 1..68, then its name)")
        if not _UINT.match(tokens[0]) or not 1 <= int(tokens[0]) <= N_FAPS:
            raise self.error(no, f"bad FAP number {tokens[0]!r} (expected 1..{N_FAPS})")
        fap = int(tokens[0])
        try:
            name = canonical_name(fap, tokens[1] if len(tokens) > 1 else "")
        except ValueError as e:
            raise self.error(no, str(e)) from None
        first = self.table_lines.setdefault((fap, name), no)
        if first != no:
            raise self.error(no, f"second table for MIAP {fap} {name} (the first is at line {first})")
        self.table = ParameterTable(fap, name)
        self.tables.append(self.table)

    def fapu_line(self, no: int, tokens: list[str]) -> None:
        self.close()
        self.table = None
        if self.fapu is not None:
            raise self.error(no, "second FAPU line (the FAPU are given once)")
        if len(tokens) % 2:
            raise self.error(no, "expected 'FAPU name value ...' pairs")
        fapu: dict[str, float] = {}
        for name, value in zip(tokens[::2], tokens[1::2]):
            if name not in FAPU_NAMES:
                raise self.error(no, f"unknown FAPU {name!r} (expected {', '.join(FAPU_NAMES)})")
            if name in fapu:
                raise self.error(no, f"FAPU {name} given twice")
            (v,) = self.floats([value], no, f"FAPU {name}")
            if not v > 0:
                raise self.error(no, f"FAPU {name} must be > 0, got {value}")
            fapu[name] = v
        missing = [u for u in FAPU_NAMES if u not in fapu]
        if missing:
            raise self.error(no, f"FAPU line lacks {', '.join(missing)} (expected all of {', '.join(FAPU_NAMES)})")
        self.fapu = {u: fapu[u] for u in FAPU_NAMES}

    def temporal_start(self, no: int, tokens: list[str]) -> None:
        self.close()
        self.table = None
        if not 1 <= len(tokens) <= 2 or not _KEY.match(tokens[0]):
            raise self.error(no, "expected 'TEMPORAL kind [name]' (kind a word such as expression or blink)")
        self.block = _Temporal(tokens[0], tokens[1] if len(tokens) > 1 else "", no)

    def temporal_field(self, no: int, raw_key: str, tokens: list[str]) -> None:
        b = self.block
        if not _KEY.match(raw_key):
            raise self.error(no, f"TEMPORAL {b.kind}: bad key {raw_key!r} (expected a word before ':')")
        if any(k == raw_key for k, _ in b.fields):
            raise self.error(no, f"TEMPORAL {b.kind}: key {raw_key!r} given twice")
        b.fields.append((raw_key, tokens))

    def need_table(self, no: int, what: str) -> None:
        if self.table is None:
            raise self.error(no, f"{what} outside a table (expected a 'MIAP n name' line first)")

    def mesh_start(self, no: int, tokens: list[str]) -> None:
        self.close()
        self.need_table(no, "IndexedFaceSet:")
        if len(tokens) != 1:
            raise self.error(no, "expected 'IndexedFaceSet: NODE' (one DEF name)")
        if any(m.node == tokens[0] for m in self.table.meshes):
            raise self.error(no, f"IndexedFaceSet {tokens[0]!r} already has a block in MIAP "
                                 f"{self.table.fap} {self.table.name}")
        self.block = _Mesh(tokens[0], no)

    def transform_start(self, no: int, tokens: list[str]) -> None:
        self.close()
        self.need_table(no, "Transform:")
        if len(tokens) != 2 or tokens[1].lower() not in FIELDS:
            raise self.error(no, "expected 'Transform: NODE FIELD' with FIELD rotation, translation or scale")
        field = tokens[1].lower()
        if any(t.node == tokens[0] and t.field == field for t in self.table.transforms):
            raise self.error(no, f"Transform {tokens[0]!r} {field} already has a block in MIAP "
                                 f"{self.table.fap} {self.table.name}")
        self.block = _Transform(tokens[0], field, no)

    def mesh(self, no: int, what: str) -> _Mesh:
        if not isinstance(self.block, _Mesh):
            raise self.error(no, f"{what} outside a mesh block (expected 'IndexedFaceSet: NODE' first)")
        return self.block

    def borders(self, no: int, tokens: list[str]) -> None:
        m = self.mesh(no, "interval borders:")
        if m.borders is not None:
            raise self.error(no, "second 'interval borders:' line in this block")
        bad = [t for t in tokens if not _INT.match(t) or abs(int(t)) >= _INT32]
        if bad:
            raise self.error(no, f"interval borders must be integers (32-bit), got {bad[0]!r}")
        b = np.array([int(t) for t in tokens], dtype=np.int64)
        if len(b) < 2:
            raise self.error(no, "need at least two interval borders (one interval)")
        if np.count_nonzero(b == 0) != 1:
            raise self.error(no, f"exactly one interval border must be 0 (found {np.count_nonzero(b == 0)})")
        if np.any(np.diff(b) <= 0):
            i = int(np.flatnonzero(np.diff(b) <= 0)[0])
            raise self.error(no, f"interval borders must be strictly increasing ({b[i]} then {b[i + 1]})")
        m.borders = b

    def displacements(self, no: int, tokens: list[str]) -> None:
        m = self.mesh(no, "displacements:")
        if m.borders is None:
            raise self.error(no, "'displacements:' before 'interval borders:'")
        if m.started or tokens:
            raise self.error(no, "expected one bare 'displacements:' line, then 'vertex' lines")
        m.started = True

    def vertex(self, no: int, parts: list[str]) -> None:
        m = self.mesh(no, "vertex")
        if not m.started:
            raise self.error(no, "vertex line before 'displacements:'")
        k = len(m.borders) - 1
        if len(parts) != 2 + 3 * k:
            raise self.error(no, f"vertex line needs an index and {3 * k} numbers ({k} intervals, dx dy dz "
                                 f"each), got {len(parts) - 1} values")
        if not _UINT.match(parts[1]) or int(parts[1]) >= _INT32:
            raise self.error(no, f"vertex index must be a non-negative integer, got {parts[1]!r}")
        try:
            m.rows.append(list(map(float, parts[2:])))   # finiteness is checked per block
        except ValueError:
            self.floats(parts[2:], no, "displacement")
        m.vertices.append(int(parts[1]))
        m.lines.append(no)

    def transform(self, no: int, what: str) -> _Transform:
        if not isinstance(self.block, _Transform):
            raise self.error(no, f"{what} outside a transform block (expected 'Transform: NODE FIELD' first)")
        return self.block

    def neutral(self, no: int, tokens: list[str]) -> None:
        t = self.transform(no, "neutral value:")
        n = 4 if t.field == "rotation" else 3
        if t.neutral is not None:
            raise self.error(no, "second 'neutral value:' line in this block")
        if len(tokens) != n:
            what = "axis x y z and angle" if n == 4 else "x y z"
            raise self.error(no, f"{t.field} neutral value needs {n} numbers ({what}), got {len(tokens)}")
        t.neutral = self.floats(tokens, no, "neutral value")
        if n == 4 and not any(t.neutral[:3]):
            raise self.error(no, "rotation axis must not be 0 0 0")

    def direction(self, no: int, tokens: list[str]) -> None:
        t = self.transform(no, "direction:")
        if t.direction is not None:
            raise self.error(no, "second 'direction:' line in this block")
        if t.field == "rotation":
            if len(tokens) != 1:
                raise self.error(no, f"a rotation's direction is one number (its angle rate), got {len(tokens)}")
        elif len(tokens) != 3:
            raise self.error(no, f"direction needs 3 numbers (dx dy dz), got {len(tokens)}")
        t.direction = self.floats(tokens, no, "direction")

    # -- closing blocks ------------------------------------------------------------------
    def close(self) -> None:
        b, self.block = self.block, None
        if isinstance(b, _Mesh):
            self.close_mesh(b)
        elif isinstance(b, _Transform):
            if b.neutral is None:
                raise self.error(b.line, f"Transform {b.node!r} {b.field}: missing 'neutral value:' line")
            if b.field != "rotation" and b.direction is None:
                raise self.error(b.line, f"Transform {b.node!r} {b.field}: missing 'direction:' line")
            self.table.transforms.append(TransformTable(b.node, b.field, b.neutral, b.direction))
        elif isinstance(b, _Temporal):
            self.temporal.append(TemporalBlock(b.kind, b.name, b.fields))

    def close_mesh(self, m: _Mesh) -> None:
        if m.borders is None or not m.started:
            raise self.error(m.line, f"IndexedFaceSet {m.node!r}: expected 'interval borders:' and "
                                     f"'displacements:' lines")
        v = np.array(m.vertices, dtype=np.int64)
        uniq, first = np.unique(v, return_index=True)
        if len(uniq) != len(v):
            dup = np.setdiff1d(np.arange(len(v)), first)[0]
            raise self.error(m.lines[dup], f"vertex {v[dup]} listed twice in the IndexedFaceSet {m.node!r} block")
        k = len(m.borders) - 1
        d = np.array(m.rows, dtype=np.float64).reshape(len(v), k, 3)
        bad = ~np.isfinite(d).all(axis=(1, 2))
        if bad.any():
            raise self.error(m.lines[int(np.argmax(bad))], "displacement: numbers must be finite")
        self.table.meshes.append(MeshTable(m.node, m.borders, v, d))

    def finish(self, last_line: int) -> ADT:
        self.close()
        if self.fapu is None:
            raise self.error(last_line, "no FAPU line (expected 'FAPU ES0 v IRISD0 v ENS0 v MNS0 v MW0 v')")
        return ADT(self.fapu, self.tables, self.temporal)


def _is_float(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False


def _strip(line: str) -> str | None:
    """The statement part of a line, or None for an unbalanced parenthesis."""
    s = line.split("#", 1)[0]
    while True:
        t = _REMARK.sub(" ", s)
        if t == s:
            break
        s = t
    return None if "(" in s or ")" in s else s.strip()


def parse_text(text: str, path=None) -> ADT:
    lines = text.removeprefix("\ufeff").split("\n")
    if lines[0].rstrip() != HEADER:
        raise InputError(f"expected the header line {HEADER!r}", path=path, line=1)
    p = _Parser(path)
    for no, raw in enumerate(lines[1:], start=2):
        if not raw.strip():
            if isinstance(p.block, _Temporal):
                p.close()
            continue
        s = _strip(raw) if ("#" in raw or "(" in raw or ")" in raw) else raw.strip()
        if s is None:
            raise p.error(no, "unbalanced parenthesis (remarks are written '(like this)')")
        if s:
            p.statement(no, s)
    return p.finish(len(lines))
