"""The amplitudes a contact sheet shows each ADT parameter at (rule: pipeline.commands_play).

Outer interval borders where the table has mesh blocks; else the FAP table's usable range;
else ±1024 FAP units (0..1024 for unidirectional FAPs).  Visemes and expressions: 0..63.
Where the range starts at 0 (unidirectional FAPs, visemes, expressions) the sheet's "minimum"
would only repeat the neutral, so half the maximum is shown instead.
"""

from __future__ import annotations

from headmodel.faps import fap_by_number
from pipeline.pose_values import merge_values

__all__ = ["amplitude_range", "table_extremes"]

_FALLBACK = 1024


def amplitude_range(table) -> tuple[float, float]:
    """(min, max) amplitude of one :class:`headmodel.adt.ParameterTable`."""
    if table.meshes:
        lo = min(int(m.borders[0]) for m in table.meshes)
        hi = max(int(m.borders[-1]) for m in table.meshes)
    elif table.fap in (1, 2):
        lo, hi = 0, 63
    else:
        f = fap_by_number(table.fap)
        if f.range_min is not None and f.range_max is not None:
            lo, hi = f.range_min, f.range_max
        else:
            lo, hi = (-_FALLBACK if f.bidirectional else 0), _FALLBACK
    if table.fap in (1, 2):
        lo, hi = max(lo, 0), min(hi, 63)
    return float(lo), float(hi)


def _values(table, amplitude: float):
    if table.fap == 1:
        return merge_values(None, {"viseme": (table.select, 0, int(amplitude))})
    if table.fap == 2:
        return merge_values(None, {"expression": (table.select, int(amplitude), 0, 0)})
    return merge_values(None, {table.fap: amplitude})


def table_extremes(adt) -> list[tuple[str, tuple, tuple]]:
    """For each table in file order: (label '3 open_jaw' / '1 viseme aa', (min, FAPValues),
    (max, FAPValues)); min is half of max where the range starts at 0 (module docstring)."""
    out = []
    for t in adt.tables:
        lo, hi = amplitude_range(t)
        if lo == 0:
            lo = hi / 2 if t.fap not in (1, 2) else float(round(hi / 2))
        kind = {1: "viseme ", 2: "expression "}.get(t.fap, "")
        out.append((f"{t.fap} {kind}{t.name}", (lo, _values(t, lo)), (hi, _values(t, hi))))
    return out
