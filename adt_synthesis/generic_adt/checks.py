"""Does each table move its feature point as its FAP says?  (used by the build and the tests)

For a FAP in a distance unit, played at each end of its usable range (the lids' opening
side: at the end it was captured to, :data:`eyes.LID_OPENING_MAX`), the feature point's
coordinate along the FAP's axis must change by F * FAPU within :data:`REL_TOL` (+0.05 mm).
Rotations in AU: the Transform's angle must be F * 1e-5 rad and a probe point must move
the FAP's way.
"""

from __future__ import annotations

import numpy as np

from headmodel.faps import fap_by_number

from .context import AXES, Ctx
from .eyes import LID_OPENING_MAX
from headmodel.adt_eval import CompiledADT
from headmodel.faps import EXPRESSIONS, VISEMES

__all__ = ["REL_TOL", "fp_world", "check_ends", "check_adt", "PROBES"]

REL_TOL = 0.03
# rotation FAPs: (probe feature point, axis index, sign of its motion for F > 0)
PROBES = {23: ("3.5", 0, 1.0), 24: ("3.6", 0, 1.0), 25: ("3.5", 1, -1.0), 26: ("3.6", 1, -1.0),
          47: ("6.3", 1, 1.0), 48: ("9.3", 1, -1.0), 49: ("9.3", 0, 1.0), 50: ("11.4", 0, -1.0)}


def fp_world(ctx: Ctx, scene, label: str) -> np.ndarray:
    """(3,) world position of feature point ``label`` on ``scene`` (ctx's resolution)."""
    mesh, v, w = ctx.fp_ref(label)
    return w @ scene.world_points(mesh)[v]


def check_ends(adt, ctx: Ctx, fap_no: int) -> list[str]:
    """Problems of one low-level table at its range ends ([] when it behaves)."""

    fap = fap_by_number(fap_no)
    table = adt.table(fap_no)
    if table is None:
        return [f"{fap_no} {fap.name}: no table"]
    if fap_no in (29, 30):
        return []                                  # pupils: no feature point motion (tests)
    one = type(adt)(fapu=adt.fapu, tables=[table])
    comp = CompiledADT(one, ctx.scene)
    ends = [fap.range_max] + ([fap.range_min] if fap.bidirectional else [])
    if fap_no in (19, 20):
        ends = [fap.range_max, -LID_OPENING_MAX]
    if fap_no in PROBES:
        return _rotation_ends(table, comp, ctx, fap, ends)
    axis, sign = AXES[fap.positive_motion]
    mm = ctx.unit_mm(fap.unit)
    p0 = fp_world(ctx, ctx.scene, fap.fdp)
    out = []
    for F in ends:
        moved = fp_world(ctx, comp.apply(ctx.scene, {fap_no: F}), fap.fdp) - p0
        want = F * mm * sign
        if abs(moved[axis] - want) > REL_TOL * abs(want) + 0.05:
            out.append(f"{fap_no} {fap.name} at {F}: {fap.fdp} moved {moved[axis]:+.3f} mm along axis {axis}, "
                       f"expected {want:+.3f}")
    return out


def _rotation_ends(table, comp, ctx, fap, ends) -> list[str]:
    label, axis, sign = PROBES[fap.number]
    p0 = fp_world(ctx, ctx.scene, label)
    out = []
    for F in ends:
        moved = fp_world(ctx, comp.apply(ctx.scene, {fap.number: F}), label) - p0
        if np.sign(moved[axis]) != np.sign(F) * sign or abs(moved[axis]) < 1e-3:
            out.append(f"{fap.number} {fap.name} at {F}: {label} moved {moved[axis]:+.3f} along axis {axis}")
        for tr in table.transforms:
            angle = comp.transform_fields({fap.number: F})[tr.node]["rotation"][3] - tr.neutral[3]
            if abs(abs(angle) - abs(F) * 1e-5) > 1e-9 * max(1.0, abs(F)):
                out.append(f"{fap.number} {fap.name} at {F}: {tr.node} turned {angle} rad, expected {F * 1e-5}")
    return out


def check_adt(adt, ctx: Ctx) -> list[str]:
    """Every problem found: missing tables, feature points that move the wrong way."""

    out = []
    for n in range(3, 69):
        out += check_ends(adt, ctx, n)
    out += [f"no viseme {v}" for v in VISEMES[1:] if adt.table(1, v) is None]
    out += [f"no expression {e}" for e in EXPRESSIONS[1:] if adt.table(2, e) is None]
    return out
