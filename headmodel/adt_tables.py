"""The ADT data model: parameter tables of mesh and Transform blocks, temporal blocks, the FAPU scale.

A leaf of :mod:`headmodel.adt` (which re-exports every name here): the text reader and the
FaceDefTables export build these objects without importing the text format's module."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from headmodel.faps import (EXPRESSIONS, VISEMES, expression_number, fap_by_number,
                            fap_number, viseme_number)


__all__ = ["HEADER", "FIELDS", "AU", "MeshTable", "TransformTable", "ParameterTable", "TemporalBlock", "ADT",
           "canonical_name", "fapu_scale", "format_number", "format_numbers"]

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


def canonical_name(fap: int, name: str | None) -> str:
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
        self.name = canonical_name(self.fap, self.name)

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
        want = canonical_name(n, name)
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


def format_number(x: float) -> str:
    """``repr`` of a float with ".0" dropped: the shortest text that reads back to the same float."""
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def format_numbers(a: np.ndarray) -> list[str]:
    """:func:`format_number` of every value of an array, flattened."""
    return [s[:-2] if s.endswith(".0") else s for s in map(repr, np.asarray(a, dtype=np.float64).ravel().tolist())]
