"""Animation Definition Tables (ADTs): the data model, the text format and its validation.

The text format is DESIGN.md "The ADT text format".  One statement per line; ``#`` starts a
comment to the end of the line and parenthesised remarks such as ``(axis)`` are ignored;
keywords are case-insensitive; blank lines only matter inside TEMPORAL blocks::

    #AnimationDefinitionTables V1.0 utf8          first line, required
    FAPU ES0 69.2 IRISD0 11.9 ENS0 31 MNS0 22.4 MW0 51.3    once; all five; > 0, model units
    MIAP n [name]                  a table for FAP n (1..68); for 1 / 2 the viseme / expression
                                   name (required), for 3..68 optional and checked
    IndexedFaceSet: NODE           a mesh block of the current table, then:
    interval borders: I0 .. IK       integers, strictly increasing, exactly one of them 0
    displacements:
    vertex i dx dy dz ...            index into NODE's points, K triples (one per interval)
    Transform: NODE FIELD          FIELD rotation | translation | scale, then:
    neutral value: ...               rotation: ax ay az angle (rad); translation/scale: x y z
    direction: dx dy dz              translation and scale; for a rotation optional
                                     'direction: r' (angle rate, default 1): angle =
                                     neutral + r * F * FAPU (MPEG-4 rotationDef's angle)
    TEMPORAL kind [name]           a temporal block (meanings: headmodel.temporal), then
    key: value ...                   lines; key [A-Za-z_][A-Za-z0-9_]*, values are tokens;
                                     the block ends at a blank line or the next MIAP /
                                     TEMPORAL / FAPU line.

A node has at most one block per table (one per Transform field).  Each InputError names
the line and what was expected.  :func:`dumps` writes floats with ``repr`` (".0" dropped),
which round-trips exactly: ``parse(dumps(adt)) == adt``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from headmodel.adt_lines import vertex_line
from headmodel.errors import InputError
from headmodel.faps import (EXPRESSIONS, FAPU_NAMES, VISEMES, expression_number, fap_by_number,
                            fap_number, viseme_number)
from headmodel.scenegraph import IndexedFaceSet, Scene, Transform

__all__ = ["HEADER", "FIELDS", "MeshTable", "TransformTable", "ParameterTable", "TemporalBlock",
           "ADT", "fapu_scale", "parse", "read", "dumps", "write", "validate"]

HEADER = "#AnimationDefinitionTables V1.0 utf8"
FIELDS = ("rotation", "translation", "scale")
AU = 1e-5  # radians per angle unit


@dataclass(eq=False)
class MeshTable:
    """Piecewise-linear vertex motion of one IndexedFaceSet.

    borders       : (K+1,) int64 interval borders in FAP units, strictly increasing, one 0
    vertices      : (M,) int64 indices into the IndexedFaceSet's points, no repeats
    displacements : (M, K, 3) float64 motion per unit of |F| (times FAPU) in each interval
    """

    node: str
    borders: np.ndarray
    vertices: np.ndarray
    displacements: np.ndarray

    def __post_init__(self) -> None:
        self.borders = np.asarray(self.borders, dtype=np.int64).reshape(-1)
        self.vertices = np.asarray(self.vertices, dtype=np.int64).reshape(-1)
        k = max(len(self.borders) - 1, 0)
        self.displacements = np.asarray(self.displacements, dtype=np.float64).reshape(len(self.vertices), k, 3)

    @property
    def n_intervals(self) -> int:
        return len(self.borders) - 1

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MeshTable):
            return NotImplemented
        return (self.node == other.node and np.array_equal(self.borders, other.borders)
                and np.array_equal(self.vertices, other.vertices)
                and np.array_equal(self.displacements, other.displacements))


@dataclass(eq=False)
class TransformTable:
    """A FAP driving one field of a Transform.

    field     : 'rotation' | 'translation' | 'scale'
    neutral   : (4,) axis + angle (rotation) or (3,) float64 value at amplitude 0
    direction : (3,) float64 change per F (times FAPU for translation); for a rotation None
                (rate 1) or (1,) the angle rate r: angle = neutral + r * F * FAPU.  The rate
                lets a FAP in distance units (open_jaw, MNS) drive a rotation (the jaw).
    """

    node: str
    field: str
    neutral: np.ndarray
    direction: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.field not in FIELDS:
            raise ValueError(f"field must be one of {FIELDS}, got {self.field!r}")
        n = 4 if self.field == "rotation" else 3
        self.neutral = np.asarray(self.neutral, dtype=np.float64).reshape(n)
        if self.direction is not None:
            self.direction = np.asarray(self.direction, dtype=np.float64).reshape(
                1 if self.field == "rotation" else 3)

    @property
    def rate(self) -> float:
        """Angle rate of a rotation table (1 unless a 'direction: r' line says otherwise)."""
        return 1.0 if self.direction is None else float(self.direction[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TransformTable):
            return NotImplemented
        same_dir = (self.direction is None and other.direction is None) or (
            self.direction is not None and other.direction is not None
            and np.array_equal(self.direction, other.direction))
        return (self.node == other.node and self.field == other.field
                and np.array_equal(self.neutral, other.neutral) and same_dir)


def _canonical_name(fap: int, name: str | None) -> str:
    """The table name for FAP ``fap``: viseme / expression name, or the FAP's own name."""
    if fap == 1:
        v = viseme_number(name) if name else 0
        if v == 0:
            raise ValueError(f"MIAP 1 needs a viseme name ({', '.join(VISEMES[1:])})")
        return VISEMES[v]
    if fap == 2:
        e = expression_number(name) if name else 0
        if e == 0:
            raise ValueError(f"MIAP 2 needs an expression name ({', '.join(EXPRESSIONS[1:])})")
        return EXPRESSIONS[e]
    own = fap_by_number(fap).name
    if name and fap_number(name) != fap:
        raise ValueError(f"MIAP {fap} is {own}, not {name}")
    return own


@dataclass(eq=False)
class ParameterTable:
    """All of one parameter's motion: fap 1 = viseme ``name``, 2 = expression ``name``,
    3..68 low-level (``name`` = the FAP's table name, filled in when empty)."""

    fap: int
    name: str = ""
    meshes: list[MeshTable] = field(default_factory=list)
    transforms: list[TransformTable] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.fap = fap_number(int(self.fap))
        self.name = _canonical_name(self.fap, self.name)

    @property
    def select(self) -> int:
        """Viseme id (fap 1) or expression id (fap 2), 0 for low-level tables."""
        if self.fap == 1:
            return viseme_number(self.name)
        return expression_number(self.name) if self.fap == 2 else 0

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ParameterTable):
            return NotImplemented
        return (self.fap == other.fap and self.name == other.name and self.meshes == other.meshes
                and self.transforms == other.transforms)


class TemporalBlock(NamedTuple):
    """``TEMPORAL kind [name]`` and its ``key: values`` lines, as parsed tokens.

    Unpacks as ``(kind, name, fields)``, the form ``TemporalParameters.from_blocks`` takes;
    fields : list of (key, list of value tokens), in file order, keys unique.
    """

    kind: str
    name: str
    fields: list

    def get(self, key: str) -> list[str] | None:
        for k, v in self.fields:
            if k == key:
                return list(v)
        return None


@dataclass(eq=False)
class ADT:
    """A model's Animation Definition Tables.

    fapu     : {'ES0', 'IRISD0', 'ENS0', 'MNS0', 'MW0'} -> distance in model units (mm)
    tables   : ParameterTables in file order
    temporal : TemporalBlocks in file order
    """

    fapu: dict[str, float]
    tables: list[ParameterTable] = field(default_factory=list)
    temporal: list[TemporalBlock] = field(default_factory=list)

    def table(self, fap: int | str, name: str | None = None) -> ParameterTable | None:
        """The table of a FAP (number or name), or of a viseme / expression (``table(1, 'aa')``,
        ``table('joy')``); None when the model has none."""
        if name is None and isinstance(fap, str) and not fap.strip().isdigit():
            key = fap.strip().lower()
            if key in EXPRESSIONS[1:]:
                fap, name = 2, key
            elif key.removeprefix("viseme_") in [v.lower() for v in VISEMES[1:]]:
                fap, name = 1, key
        n = fap_number(fap)
        if n in (1, 2) and name is None:
            raise ValueError(f"FAP {n} needs a viseme / expression name")
        want = _canonical_name(n, name)
        return next((t for t in self.tables if t.fap == n and t.name == want), None)

    def temporal_block(self, kind: str, name: str = "") -> TemporalBlock | None:
        return next((b for b in self.temporal if b.kind == kind and b.name == name), None)

    def fapu_scale(self, fap: int) -> float:
        """The factor a table of ``fap`` multiplies by (see :func:`fapu_scale`)."""
        return fapu_scale(self.fapu, fap)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ADT):
            return NotImplemented
        return (self.fapu == other.fapu and self.tables == other.tables
                and [tuple(b) for b in self.temporal] == [tuple(b) for b in other.temporal])


def fapu_scale(fapu: dict[str, float], fap: int) -> float:
    """FAPU of FAP ``fap``: U0/1024 for distance units, 1e-5 rad for AU, 1 for visemes and
    expressions (their tables are in intensity units 0..63)."""
    unit = fap_by_number(fap).unit
    if unit == "AU":
        return AU
    if unit == "na":
        return 1.0
    return float(fapu[unit + "0"]) / 1024.0


# -- text ------------------------------------------------------------------------------

def read(path: str | Path) -> ADT:
    """Parse an ADT file; InputError for a missing, undecodable or malformed file."""
    try:
        text = Path(path).read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise InputError(f"cannot read ADT file: {e.strerror or e}", path=path) from None
    except UnicodeDecodeError as e:
        raise InputError(f"ADT file is not UTF-8 (byte {e.start})", path=path) from None
    return parse(text, path=path)


def parse(text: str, path=None) -> ADT:
    """Parse ADT text (grammar in the module docstring); InputError naming the line."""
    from headmodel._adt_parse import parse_text
    return parse_text(text, path)


def _num(x: float) -> str:
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def _nums(a: np.ndarray) -> list[str]:
    return [s[:-2] if s.endswith(".0") else s for s in map(repr, np.asarray(a, dtype=np.float64).ravel().tolist())]


_TOKEN = re.compile(r"[^\s#()]+\Z")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _check_temporal(b: TemporalBlock) -> None:
    if not _KEY.match(b.kind) or (b.name and not _TOKEN.match(b.name)):
        raise ValueError(f"TEMPORAL kind/name must be a word and a token, got {b.kind!r} {b.name!r}")
    for key, values in b.fields:
        if not _KEY.match(key) or key.lower() in ("indexedfaceset", "transform"):
            raise ValueError(f"TEMPORAL {b.kind}: bad key {key!r}")
        bad = [v for v in values if not _TOKEN.match(str(v))]
        if bad:
            raise ValueError(f"TEMPORAL {b.kind} {key}: values must be tokens without spaces, '#', '(' or ')'")


def dumps(adt: ADT) -> str:
    """ADT text (module docstring grammar); floats shortest-exact, so it parses back equal."""
    missing = [u for u in FAPU_NAMES if u not in adt.fapu]
    if missing:
        raise ValueError(f"FAPU lacks {', '.join(missing)}")
    out = [HEADER, "FAPU " + " ".join(f"{u} {_num(adt.fapu[u])}" for u in FAPU_NAMES)]
    for t in adt.tables:
        out += ["", f"MIAP {t.fap} {t.name}"]
        for m in t.meshes:
            out += [f"IndexedFaceSet: {m.node}", "interval borders: " + " ".join(map(str, m.borders.tolist())),
                    "displacements:"]
            nums, k3 = _nums(m.displacements), 3 * m.n_intervals
            out += [f"vertex {v} " + " ".join(nums[i * k3:(i + 1) * k3]) for i, v in enumerate(m.vertices.tolist())]
        for tr in t.transforms:
            out += [f"Transform: {tr.node} {tr.field}", "neutral value: " + " ".join(_nums(tr.neutral))]
            if tr.direction is not None:
                out.append("direction: " + " ".join(_nums(tr.direction)))
    for b in adt.temporal:
        _check_temporal(b)
        out += ["", f"TEMPORAL {b.kind} {b.name}".rstrip()]
        out += [f"{k}: {' '.join(map(str, v))}".rstrip() for k, v in b.fields]
    return "\n".join(out) + "\n"


def write(adt: ADT, path: str | Path) -> None:
    """Write :func:`dumps` atomically."""
    from headmodel.atomic import atomic_write_text
    atomic_write_text(path, dumps(adt))


# -- against a scene -----------------------------------------------------------------------

def _same_neutral(a: TransformTable, b: TransformTable) -> bool:
    if a.field != "rotation":
        return bool(np.allclose(a.neutral, b.neutral, rtol=1e-12, atol=1e-12))
    from headmodel.geometry import axis_angle_matrix
    return bool(np.allclose(axis_angle_matrix(a.neutral[:3], a.neutral[3]),
                            axis_angle_matrix(b.neutral[:3], b.neutral[3]), atol=1e-12))


def validate(adt: ADT, scene: Scene, path=None) -> None:
    """Check ``adt`` against ``scene``; InputError naming the table (MIAP n name) and node.

    Mesh tables must name an IndexedFaceSet and index below its n_points; transform tables
    must name a Transform; tables on the same Transform field must share the neutral value.
    """
    names = scene.names()
    neutral: dict[tuple[str, str], tuple[TransformTable, str]] = {}
    for t in adt.tables:
        where = f"MIAP {t.fap} {t.name}"
        for m in t.meshes:
            node = names.get(m.node)
            if not isinstance(node, IndexedFaceSet):
                raise InputError(f"{where}: no IndexedFaceSet DEF {m.node!r} in the model", path=path)
            if len(m.vertices) and (m.vertices.min() < 0 or m.vertices.max() >= node.n_points):
                bad = int(m.vertices.max())
                raise InputError(f"{where}: IndexedFaceSet {m.node!r} has {node.n_points} points, the table "
                                 f"indexes vertex {bad}", path=path,
                                 line=vertex_line(path, t.fap, t.name, m.node, bad) if path is not None else None)
        for tr in t.transforms:
            if not isinstance(names.get(tr.node), Transform):
                raise InputError(f"{where}: no Transform DEF {tr.node!r} in the model", path=path)
            if tr.field == "rotation" and not np.linalg.norm(tr.neutral[:3]) > 0:
                raise InputError(f"{where}: Transform {tr.node!r} rotation axis is zero", path=path)
            first = neutral.setdefault((tr.node, tr.field), (tr, where))
            if not _same_neutral(first[0], tr):
                raise InputError(f"{where}: Transform {tr.node!r} {tr.field} neutral value differs from "
                                 f"the one in {first[1]}", path=path)
