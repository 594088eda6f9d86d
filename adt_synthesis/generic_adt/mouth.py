"""Jaw, lips, lip corners and chin: FAPs 3..18 and 51..60.

- open_jaw: the lower teeth, tongue and the jaw skin turn about the Jaw Transform's centre
  (the condyles' axis, +x), the skin by :attr:`Ctx.jaw_weight`; the angle is linear in the
  amplitude (so the lower teeth are one Jaw rotation table) with its rate set so the chin
  (2.1) drops exactly 1080 MNS at the range end; the skin's arc is captured at 1/3, 2/3, 1.
- thrust_jaw / shift_jaw: the same parts translated.
- lip points: a compact smooth kernel of the distance along the mouth (x) times one of the
  geodesic distance from the lip's contact contour (centred on the point's), times the upper-lip field (upper-lip FAPs) or its complement (lower lip), times a
  left/right half mask for sided points; linear through 0.
- lip corners raised: MakeHuman's mouth-corner-puller (smile) up, mouth-depression down,
  each cut to one side by the half mask.
"""

from __future__ import annotations

import numpy as np

from headmodel.faps import fap_by_number

from .context import Ctx, kernel
from .motions import Rotation, Spec, linear

__all__ = ["mouth_specs", "jaw_rotation", "spread"]


def spread(end: int, n: int) -> list[int]:
    """[end/n, 2 end/n, ..., end] rounded: captures along a nonlinear motion."""
    return [int(round(end * k / n)) for k in range(1, n + 1)]


def _pattern(w: np.ndarray, direction) -> dict:
    return {"Face": w[:, None] * np.asarray(direction, dtype=np.float64)[None]}


def _lip(ctx: Ctx, label: str, radius: tuple, part: str, sided: float | None) -> np.ndarray:
    """Kernel of a lip point: along the mouth (x, flat-topped) times across it (the
    geodesic distance from the lip's contact contour, centred on the point's own)."""
    rx, rg = radius
    dx = np.abs(ctx.world["Face"][:, 0] - ctx.pos[label][0])
    plateau = 0.3 * rx                       # a flat top: the lip moves as a whole, not as a peak
    up, lo, cl, cr = ctx.contact
    seeds = {"upper": up, "lower": lo}.get(part, up + lo) + [cl, cr]
    dc = ctx.geodesic(seeds)
    across = np.abs(dc - ctx.fp_motion({"Face": dc[:, None]}, label)[0])
    w = kernel(np.maximum(dx - plateau, 0.0), rx - plateau) * kernel(across, rg)
    if part == "upper":
        w = w * ctx.upper
    elif part == "lower":
        w = w * (1.0 - ctx.upper)
    if sided is not None:
        w = w * ctx.side(sided)
    return w


def jaw_rotation(ctx: Ctx) -> Rotation:
    """open_jaw's motion (see module doc)."""
    fap = fap_by_number(3)
    pivot = ctx.scene.node("Jaw").center.copy()
    weights = {"Face": ctx.jaw_weight, "LowerTeeth": np.ones(len(ctx.world["LowerTeeth"])),
               "Tongue": np.ones(len(ctx.world["Tongue"]))}
    mm = ctx.unit_mm(fap.unit)
    probe = Rotation(ctx, weights, pivot, np.array([1.0, 0.0, 0.0]), solve_on=("2.1", 1, -mm), max_angle=0.9)
    end = fap.range_max
    return Rotation(ctx, weights, pivot, np.array([1.0, 0.0, 0.0]), rate=probe.angle(float(end)) / end)


def _jaw_translation(ctx: Ctx, fap_no: int, direction) -> Spec:
    fap = fap_by_number(fap_no)
    d = np.asarray(direction, dtype=np.float64)
    pat = _pattern(ctx.jaw_weight, d)
    pat["LowerTeeth"] = np.broadcast_to(d, ctx.world["LowerTeeth"].shape).copy()
    pat["Tongue"] = np.broadcast_to(d, ctx.world["Tongue"].shape).copy()
    return Spec(fap_no, fap.name, linear(ctx, fap, "2.1", pat), [fap.range_max])


# (fap, feature point, kernel radii (along x, geodesic) mm, lip part, side or None, + direction)
_LIPS = [
    (4, "2.2", (22, 16), "upper", None, (0, -1, 0)), (5, "2.3", (22, 16), "lower", None, (0, 1, 0)),
    (6, "2.4", (16, 20), "both", 1.0, (1, 0, -0.5)), (7, "2.5", (16, 20), "both", -1.0, (-1, 0, -0.5)),
    (8, "2.6", (14, 18), "upper", 1.0, (0, -1, 0)), (9, "2.7", (14, 18), "upper", -1.0, (0, -1, 0)),
    (10, "2.8", (14, 20), "lower", 1.0, (0, 1, 0)), (11, "2.9", (14, 20), "lower", -1.0, (0, 1, 0)),
    (16, "2.3", (24, 20), "lower", None, (0, 0, 1)), (17, "2.2", (24, 20), "upper", None, (0, 0, 1)),
    (18, "2.10", (22, 22), "lower", None, (0, 1, 0.3)),
    (51, "8.1", (22, 16), "upper", None, (0, -1, 0)), (52, "8.2", (22, 16), "lower", None, (0, 1, 0)),
    (53, "8.3", (16, 22), "both", 1.0, (1, 0, -0.5)), (54, "8.4", (16, 22), "both", -1.0, (-1, 0, -0.5)),
    (55, "8.5", (14, 18), "upper", 1.0, (0, -1, 0)), (56, "8.6", (14, 18), "upper", -1.0, (0, -1, 0)),
    (57, "8.7", (14, 20), "lower", 1.0, (0, 1, 0)), (58, "8.8", (14, 20), "lower", -1.0, (0, 1, 0)),
]
# lip corners raised (+) / lowered (-): (fap, feature point, side)
_CORNERS = [(12, "2.4", 1.0), (13, "2.5", -1.0), (59, "8.3", 1.0), (60, "8.4", -1.0)]


def _half_unit(ctx: Ctx, name: str, sign: float) -> dict:
    d = ctx.unit(name)
    return {"Face": d["Face"] * ctx.side(sign)[:, None]}


def mouth_specs(ctx: Ctx) -> list[Spec]:
    """Specs of FAPs 3..18 and 51..60."""
    f3 = fap_by_number(3)
    out = [Spec(3, f3.name, jaw_rotation(ctx), spread(f3.range_max, 3)),
           _jaw_translation(ctx, 14, (0, 0, 1)), _jaw_translation(ctx, 15, (-1, 0, 0))]
    for no, label, radius, part, sided, direction in _LIPS:
        fap = fap_by_number(no)
        pat = _pattern(_lip(ctx, label, radius, part, sided), direction)
        out.append(Spec(no, fap.name, linear(ctx, fap, label, pat), [fap.range_max]))
    for no, label, sided in _CORNERS:
        fap = fap_by_number(no)
        up = _half_unit(ctx, "mouth-corner-puller", sided)
        down = _half_unit(ctx, "mouth-depression", sided)
        out.append(Spec(no, fap.name, linear(ctx, fap, label, up, down), [fap.range_min, fap.range_max]))
    return sorted(out, key=lambda s: s.fap)
