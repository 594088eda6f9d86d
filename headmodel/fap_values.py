"""One frame of FAP amplitudes: low-level FAPs plus the viseme and expression fields.

``FAPValues`` mirrors one frame of ``headmodel.formats.fap.FAPStream``; :func:`fap_values`
builds one from a mapping the command line can produce (``open_jaw=512,joy=63``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from headmodel.errors import InputError
from headmodel.faps import (EXPRESSIONS, N_FAPS, VISEMES, expression_number, fap_number,
                            viseme_number)

__all__ = ["FAPValues", "fap_values", "as_fap_values", "VISEME_KEYS", "EXPRESSION_KEYS"]

VISEME_KEYS = ("viseme_select1", "viseme_select2", "viseme_blend")
EXPRESSION_KEYS = ("expression_select1", "expression_intensity1", "expression_select2",
                   "expression_intensity2")


@dataclass
class FAPValues:
    """One frame of FAP amplitudes.

    low        : (68,) float64, low[n-1] = amplitude of FAP n in FAP units (n = 3..68);
                 low[0], low[1] are ignored and NaN (not transmitted) counts as 0 — the
                 layout of a ``FAPStream.values`` row
    viseme     : (3,) float64 viseme_select1, viseme_select2 (ids 0..14), viseme_blend 0..63
    expression : (4,) float64 expression_select1, intensity1, expression_select2, intensity2
                 (ids 0..6, intensities 0..63)
    Longer viseme / expression rows (FAPStream's (4,) / (6,)) are cut to these fields.
    """

    low: np.ndarray = field(default_factory=lambda: np.zeros(N_FAPS))
    viseme: np.ndarray = field(default_factory=lambda: np.zeros(3))
    expression: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def __post_init__(self) -> None:
        low = np.array(self.low, dtype=np.float64).reshape(N_FAPS)
        low[:2] = 0.0
        self.low = np.nan_to_num(low, nan=0.0, posinf=np.inf, neginf=-np.inf)
        self.viseme = np.array(self.viseme, dtype=np.float64).reshape(-1)[:3]
        self.expression = np.array(self.expression, dtype=np.float64).reshape(-1)[:4]
        if len(self.viseme) != 3 or len(self.expression) != 4:
            raise ValueError("viseme needs 3 fields and expression 4")
        if not (np.isfinite(self.low).all() and np.isfinite(self.viseme).all()
                and np.isfinite(self.expression).all()):
            raise ValueError("FAP values must be finite")


def _number(key, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{key}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{key}: value must be finite, got {value!r}")
    return v


def _select(key, value, lookup) -> float:
    if isinstance(value, (int, np.integer)) or (isinstance(value, str) and value.strip().isdigit()):
        value = int(value)
    elif isinstance(value, float) and value.is_integer():
        value = int(value)
    try:
        return float(lookup(value))
    except ValueError as e:
        raise InputError(f"{key}: {e}") from None


def _high_level(key: str, value, fv: dict) -> bool:
    """Handle a viseme / expression key; False when ``key`` is not one."""
    k = key.strip().lower()
    if k in VISEME_KEYS:
        i = VISEME_KEYS.index(k)
        fv["viseme"][i] = _number(k, value) if i == 2 else _select(k, value, viseme_number)
    elif k in EXPRESSION_KEYS:
        i = EXPRESSION_KEYS.index(k)
        fv["expression"][i] = _number(k, value) if i % 2 else _select(k, value, expression_number)
    elif k == "viseme":
        if isinstance(value, (tuple, list, np.ndarray)):
            if len(value) != 3:
                raise InputError("viseme: expected (select1, select2, blend)")
            for kk, vv in zip(VISEME_KEYS, value):
                _high_level(kk, vv, fv)
        else:
            fv["viseme"][:] = [_select(k, value, viseme_number), 0.0, 63.0]
    elif k == "expression":
        value = value if isinstance(value, (tuple, list, np.ndarray)) else (value, 63)
        if len(value) not in (2, 4):
            raise InputError("expression: expected a name, (name, intensity) or the 4 fields")
        for kk, vv in zip(EXPRESSION_KEYS, value):
            _high_level(kk, vv, fv)
    elif k in EXPRESSIONS[1:]:
        slot = 0 if fv["expression"][0] == 0 else 2
        fv["expression"][slot:slot + 2] = [EXPRESSIONS.index(k), _number(k, value)]
    elif k.removeprefix("viseme_") in [v.lower() for v in VISEMES[1:]]:
        fv["viseme"][:] = [viseme_number(k), 0.0, _number(k, value)]
    else:
        return False
    return True


def fap_values(values=None, **kw) -> FAPValues:
    """FAPValues from a mapping such as ``{"open_jaw": 512, 3: 100, "joy": 63}``.

    Keys: a low-level FAP name, alias or number (3..68) -> amplitude in FAP units; the BIFS
    field names ``viseme_select1/2``, ``viseme_blend``, ``expression_select1/2``,
    ``expression_intensity1/2`` (selects as ids or names); ``viseme`` -> a name / id (blend
    63) or (select1, select2, blend); ``expression`` -> a name / id (intensity 63), (name,
    intensity) or the 4 fields; a viseme name -> its blend (``aa=63``); an expression name
    -> its intensity in the first free slot (``joy=63, surprise=20``).  Keywords merge into
    ``values``.  InputError naming the key for unknown names or non-finite values.
    """
    items = list(dict(values or {}).items()) + list(kw.items())
    fv = {"low": np.zeros(N_FAPS), "viseme": np.zeros(3), "expression": np.zeros(4)}
    for key, value in items:
        if isinstance(key, str) and not key.strip().isdigit() and _high_level(key, value, fv):
            continue
        try:
            n = fap_number(key if isinstance(key, str) else int(key))
        except (ValueError, TypeError):
            raise InputError(f"unknown FAP {key!r} (expected a FAP name or number 3..68, a viseme "
                             f"or expression name, or a viseme_*/expression_* field)") from None
        if n in (1, 2):
            raise InputError(f"FAP {n} is set through its fields (viseme_select1 ... / expression_select1 ...)"
                             f" or a viseme / expression name")
        fv["low"][n - 1] = _number(key, value)
    return FAPValues(**fv)


def as_fap_values(values) -> FAPValues:
    """FAPValues from FAPValues, a mapping (:func:`fap_values`), a (68,) low-level array
    (index n-1 = FAP n) or a (69,) array indexed by FAP number (index 0 ignored)."""
    if isinstance(values, FAPValues):
        return values
    if isinstance(values, dict):
        return fap_values(values)
    a = np.asarray(values, dtype=np.float64).reshape(-1)
    if a.shape == (N_FAPS + 1,):
        a = a[1:]
    if a.shape != (N_FAPS,):
        raise ValueError(f"FAP values must be FAPValues, a mapping, (68,) or (69,), got shape {a.shape}")
    return FAPValues(a)
