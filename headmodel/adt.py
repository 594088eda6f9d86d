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
from pathlib import Path

import numpy as np

from headmodel.adt_lines import vertex_line
from headmodel.errors import InputError
from headmodel.faps import (FAPU_NAMES)
from headmodel.adt_tables import (ADT, FIELDS, HEADER, MeshTable, ParameterTable, TemporalBlock, TransformTable,
                                  fapu_scale, format_number, format_numbers)
from headmodel._adt_parse import parse_text
from headmodel.scenegraph import IndexedFaceSet, Scene, Transform
from headmodel.atomic import atomic_write_text
from headmodel.geometry import axis_angle_matrix

__all__ = ["HEADER", "FIELDS", "MeshTable", "TransformTable", "ParameterTable", "TemporalBlock",
           "ADT", "AU", "canonical_name", "fapu_scale", "parse", "read", "dumps", "write", "validate"]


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
    return parse_text(text, path)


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
    out = [HEADER, "FAPU " + " ".join(f"{u} {format_number(adt.fapu[u])}" for u in FAPU_NAMES)]
    for t in adt.tables:
        out += ["", f"MIAP {t.fap} {t.name}"]
        for m in t.meshes:
            out += [f"IndexedFaceSet: {m.node}", "interval borders: " + " ".join(map(str, m.borders.tolist())),
                    "displacements:"]
            nums, k3 = format_numbers(m.displacements), 3 * m.n_intervals
            out += [f"vertex {v} " + " ".join(nums[i * k3:(i + 1) * k3]) for i, v in enumerate(m.vertices.tolist())]
        for tr in t.transforms:
            out += [f"Transform: {tr.node} {tr.field}", "neutral value: " + " ".join(format_numbers(tr.neutral))]
            if tr.direction is not None:
                out.append("direction: " + " ".join(format_numbers(tr.direction)))
    for b in adt.temporal:
        _check_temporal(b)
        out += ["", f"TEMPORAL {b.kind} {b.name}".rstrip()]
        out += [f"{k}: {' '.join(map(str, v))}".rstrip() for k, v in b.fields]
    return "\n".join(out) + "\n"


def write(adt: ADT, path: str | Path) -> None:
    """Write :func:`dumps` atomically."""
    atomic_write_text(path, dumps(adt))


# -- against a scene -----------------------------------------------------------------------

def _same_neutral(a: TransformTable, b: TransformTable) -> bool:
    if a.field != "rotation":
        return bool(np.allclose(a.neutral, b.neutral, rtol=1e-12, atol=1e-12))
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
