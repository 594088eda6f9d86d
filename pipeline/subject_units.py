"""A subject's units = "auto" made concrete before its capture scans are read.

The neutral fit finds the unit itself (``fitting.scan.frame``); capture scans and exports
are read before it in ``build`` and need a unit, so a subject with captures and units
"auto" gets the unit its neutral scan's head size says, found the same way.
"""

from __future__ import annotations

from dataclasses import replace

from headmodel.errors import InputError
from fitting.scan.cleaning import load_scan
from fitting.scan.frame import upright_scan
from headmodel.generic import load_generic_head

__all__ = ["resolve_auto_units"]


def resolve_auto_units(subject, log=print):
    """The subject with ``units`` set from its neutral scan when "auto" and it has captures
    (unchanged otherwise); InputError when the head's size names no unit ("scaled")."""
    if subject.units != "auto" or not subject.captures:
        return subject
    if subject.neutral_scan is None:
        raise InputError("units = \"auto\" needs a neutral scan to read the unit from; declare units "
                         "for photo subjects with captures", path=subject.root / "subject.toml")

    scene, fps = load_generic_head()
    up = upright_scan(load_scan(subject.neutral_scan, "auto"), scene, fps)
    unit = up.orientation.unit
    if unit == "scaled":
        raise InputError("the neutral scan's head size names no unit (a scan without scale); declare "
                         "units in subject.toml for the captures", path=subject.root / "subject.toml")
    log(f"units auto: the neutral scan's head says {unit}")
    return replace(subject, units=unit)
