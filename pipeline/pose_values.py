"""The ``--values`` syntax of ``headforge pose`` and the FAP values of one stream frame.

Comma-separated items (``--values`` may also be repeated); spaces around items are fine::

    open_jaw=512              a low-level FAP by name, alias or number (3..68), amplitude in
    19=-300                   FAP units (a number; fractions allowed)
    viseme=aa                 viseme aa alone (select1 aa, blend 63)
    viseme=aa:ih              aa and ih half and half (blend 32)
    viseme=aa:ih:20           blend 20: aa * 20/63 + ih * 43/63
    expression=joy            joy at full intensity 63
    expression=joy:40         joy at intensity 40
    expression=joy:40:surprise:20   two expressions, intensities 0..63
    joy=40  /  aa=63          shorthand: an expression / viseme name and its intensity / weight

Visemes and expressions go by name (``aa``, ``viseme_aa``, ``joy``) or id.  A parameter named
twice is an error.  Every problem is an InputError quoting the item.  Any amplitude is legal
MPEG-4, but one far outside the FAP's usable range draws a warning (:func:`range_warnings`).
"""

from __future__ import annotations

import math

import numpy as np

from headmodel.errors import InputError
from headmodel.faps import EXPRESSIONS, expression_number, fap_number, viseme_number
from headmodel.adt_eval import FAPValues
from headmodel.faps import fap_by_number

__all__ = ["parse_values", "frame_values", "merge_values", "range_warnings", "RANGE_SLACK"]

# The usable ranges (Greta's sliders) are where a face still looks like a face; a model's
# tables may reach somewhat past them, but twice as far is a typo or a unit mix-up (1e9)
# that deforms the mesh out of the picture
RANGE_SLACK = 2.0
# Greta's head sliders stop at +-1860 AU (about 1 degree), far below a real nod or turn
# (the script's default nod is 0.12 rad = 12000 AU): no warning is drawn from them
_NO_RANGE_CHECK = (48, 49, 50)

_WHERE = "--values"


def parse_values(items: str | list[str]) -> dict:
    """``'open_jaw=512,viseme=aa:ih:32'`` -> {3: 512.0, 'viseme': (10, 12, 32)}.

    returns {FAP number 3..68: amplitude, 'viseme': (select1, select2, blend),
    'expression': (select1, intensity1, select2, intensity2)} with the keys given.
    """
    texts = [items] if isinstance(items, str) else list(items)
    out: dict = {}
    for text in texts:
        for item in (s.strip() for s in text.split(",")):
            if not item:
                continue
            key, value = _item(item)
            if key in out:
                what = key if isinstance(key, str) else f"FAP {key}"
                raise InputError(f"{_WHERE}: {what} is given twice (at {item!r})")
            out[key] = value
    return out


def _item(item: str):
    if item.count("=") != 1:
        raise InputError(f"{_WHERE}: expected NAME=VALUE, got {item!r}")
    name, value = (s.strip() for s in item.split("="))
    key = name.lower()
    if key in ("viseme", "1"):
        return "viseme", _viseme(value, item)
    if key in ("expression", "2"):
        return "expression", _expression(value, item)
    if key in EXPRESSIONS[1:]:
        return "expression", (expression_number(key), _intensity(value, item), 0, 0)
    try:
        v = viseme_number(key)
    except ValueError:
        v = 0
    if v and not key.isdigit():
        return "viseme", (v, 0, _intensity(value, item))
    try:
        n = fap_number(name)
    except ValueError as e:
        raise InputError(f"{_WHERE}: {e} (at {item!r})") from None
    return n, _amplitude(value, item)


def _amplitude(text: str, item: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not math.isfinite(x) or "_" in text:
        raise InputError(f"{_WHERE}: expected a number of FAP units, got {text!r} (at {item!r})")
    return x


def _intensity(text: str, item: str) -> int:
    if not text.strip().isdigit() or not 0 <= int(text) <= 63:
        raise InputError(f"{_WHERE}: expected an intensity 0..63, got {text!r} (at {item!r})")
    return int(text)


def _select(fn, text: str, item: str) -> int:
    try:
        return fn(text.strip())
    except ValueError as e:
        raise InputError(f"{_WHERE}: {e} (at {item!r})") from None


def _viseme(value: str, item: str) -> tuple[int, int, int]:
    parts = value.split(":")
    if not 1 <= len(parts) <= 3:
        raise InputError(f"{_WHERE}: expected viseme=V1[:V2[:BLEND]], got {item!r}")
    v1 = _select(viseme_number, parts[0], item)
    v2 = _select(viseme_number, parts[1], item) if len(parts) > 1 else 0
    blend = _intensity(parts[2], item) if len(parts) > 2 else (32 if len(parts) == 2 else 63)
    return v1, v2, blend


def _expression(value: str, item: str) -> tuple[int, int, int, int]:
    parts = value.split(":")
    if len(parts) not in (1, 2, 3, 4):
        raise InputError(f"{_WHERE}: expected expression=E1[:I1[:E2[:I2]]], got {item!r}")
    e1 = _select(expression_number, parts[0], item)
    i1 = _intensity(parts[1], item) if len(parts) > 1 else 63
    e2 = _select(expression_number, parts[2], item) if len(parts) > 2 else 0
    i2 = _intensity(parts[3], item) if len(parts) > 3 else (63 if len(parts) == 3 else 0)
    return e1, i1, e2, i2


def frame_values(stream, row: int):
    """FAPValues of row ``row`` of a :class:`~headmodel.formats.fap.FAPStream` (NaN -> 0)."""

    return FAPValues(low=np.nan_to_num(stream.values[row]),
                     viseme=stream.viseme[row, :3].astype(np.float64),
                     expression=stream.expression[row, :4].astype(np.float64))


def merge_values(base, parsed: dict):
    """FAPValues ``base`` (or None: neutral) with the parsed ``--values`` items set on top."""

    low = np.zeros(68) if base is None else np.array(base.low, dtype=np.float64)
    vis = np.zeros(3) if base is None else np.array(base.viseme, dtype=np.float64)
    expr = np.zeros(4) if base is None else np.array(base.expression, dtype=np.float64)
    for key, value in parsed.items():
        if key == "viseme":
            vis = np.array(value, dtype=np.float64)
        elif key == "expression":
            expr = np.array(value, dtype=np.float64)
        else:
            low[key - 1] = value
    return FAPValues(low=low, viseme=vis, expression=expr)


def range_warnings(low) -> list[str]:
    """One line per low-level FAP (3..68) of ``low`` (68 amplitudes, FAP k at index k-1)
    farther from the middle of its usable range than :data:`RANGE_SLACK` half-widths."""

    out = []
    for n in range(3, 69):
        x = float(low[n - 1])
        f = fap_by_number(n)
        if x == 0 or not math.isfinite(x) or n in _NO_RANGE_CHECK or (f.range_min is None and f.range_max is None):
            continue
        lo = f.range_min if f.range_min is not None else -abs(f.range_max)
        hi = f.range_max if f.range_max is not None else abs(f.range_min)
        mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
        if abs(x - mid) > RANGE_SLACK * half:
            out.append(f"FAP {n} {f.name} = {x:g} is far outside its usable range {lo}..{hi} "
                       f"(the face may leave the picture)")
    return out
