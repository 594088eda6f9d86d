"""A scan's unit, read from the size of the head in it.

Scanners write metres (iPhone, Polycam, Scaniverse, FLAME), centimetres (ICT), millimetres
(Artec, EinScan) or an arbitrary photogrammetry scale.  The extent of the whole file says
little (a face alone is 0.2 m, a torso 0.9 m), but the coarse similarity fit of the generic
head (``fitting.scan.orientation``) measures the head itself: ``head_scale`` file units per
generic-head millimetre.  A person's head is the generic's size within ~15 % (adult head
heights 200-260 mm), so the file's mm per unit is ~1 / head_scale; the named unit within
``UNIT_TOLERANCE`` of it wins, otherwise the unit is "scaled": the head is taken to be the
generic's size (a photogrammetry bust without scale).

A declared unit is checked the same way: one that makes the head less than half or more
than twice the generic's size is refused with both numbers.
"""

from __future__ import annotations

import numpy as np

from headmodel.errors import InputError

__all__ = ["UNITS_MM", "UNIT_TOLERANCE", "DECLARED_HEAD_RANGE", "rough_unit_candidates",
           "infer_unit", "check_declared_unit"]

UNITS_MM = {"mm": 1.0, "cm": 10.0, "dm": 100.0, "m": 1000.0, "in": 25.4}
# a named unit is taken when it puts the head within this factor of the generic's size
# (corpus: people's head scales 0.86-1.16 of the generic, docs/scan_conventions.md)
UNIT_TOLERANCE = 1.3
# a declared unit contradicting the head's size by more than this factor is refused
DECLARED_HEAD_RANGE = (0.5, 2.0)
# largest extent of a scan in mm, from a face-only capture to a torso: candidate scales
# for the search, 1.5x apart (the coarse similarity fit absorbs +-25 %)
_ROUGH_EXTENTS_MM = (200.0, 300.0, 450.0, 700.0)


def rough_unit_candidates(points: np.ndarray, units: str = "auto") -> list[float]:
    """Candidate mm-per-unit factors for a scan's points (N, 3) in file units.

    A declared unit gives itself; "auto" gives the factors that make the scan's largest
    extent each of 200, 300, 450 and 700 mm (a face, a head, a bust, a torso)."""
    if units != "auto":
        return [UNITS_MM[units]]
    lo, hi = np.percentile(np.asarray(points, float), [0.5, 99.5], axis=0)
    ext = float(np.max(hi - lo))
    if not np.isfinite(ext) or ext <= 0:
        raise InputError("the scan has no extent (all points at one place)")
    return [e / ext for e in _ROUGH_EXTENTS_MM]


def infer_unit(mm_per_unit_at_generic_size: float) -> tuple[str, float]:
    """(unit name, mm per unit) for a scan whose head is generic-sized at this factor.

    The named unit nearest in ratio wins when within ``UNIT_TOLERANCE``; else ("scaled",
    the factor itself)."""
    k = float(mm_per_unit_at_generic_size)
    name = min(UNITS_MM, key=lambda u: abs(np.log(UNITS_MM[u] / k)))
    if abs(np.log(UNITS_MM[name] / k)) <= np.log(UNIT_TOLERANCE):
        return name, UNITS_MM[name]
    return "scaled", k


def check_declared_unit(units: str, mm_per_unit_at_generic_size: float, *, path=None) -> None:
    """Refuse a declared unit that makes the head implausibly small or large (InputError
    naming the declared unit, the head size it implies and the unit the size suggests)."""
    ratio = UNITS_MM[units] / float(mm_per_unit_at_generic_size)  # head size / generic's
    if DECLARED_HEAD_RANGE[0] <= ratio <= DECLARED_HEAD_RANGE[1]:
        return
    likely, _ = infer_unit(mm_per_unit_at_generic_size)
    hint = f"; the head's size says {likely}" if likely != "scaled" else ""
    raise InputError(f"declared unit {units} makes the head {ratio:.2g} times the size of an adult head "
                     f"(about {230 * ratio:.0f} mm crown to chin instead of about 230 mm){hint}: "
                     "fix units in subject.toml or set units = \"auto\"", path=path)
