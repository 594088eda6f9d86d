"""Eyebrows, cheeks, tongue, head, nose and ears: FAPs 31..50 and 61..68.

- eyebrows raised: MakeHuman's eyebrows-*-inner-up / -up / -extern-up units (inner, middle,
  outer brow), lowered: eyebrows-*-down for the inner brow, the raise reversed for the
  others; squeeze: a geodesic kernel about 4.1 / 4.2 above the upper lid, towards the
  midline, fading to 0 on the midline (the skin between the brows bunches).
- cheeks: puff along the surface normal, lift up and a little forward; geodesic kernels
  about 5.1..5.4 on one half of the face.
- tongue: the front of the tongue bends (weight grows with depth towards the tip) for the
  tip FAPs, a Euclidean kernel about 6.2 lifts the dorsum, tongue_roll turns each side up
  about the tongue's long axis (captured at 10000 and 30000 AU: the table's +-300 AU is
  0.17 degrees).
- head: every mesh turns rigidly about 7.1 (HeadX / HeadY / HeadZ rotation tables).
- nose: kernels about 9.1 / 9.2 (stretch), 9.3 (raise, bend).
- ears: the ear region moves rigidly, the skin round its base follows with a kernel of
  the geodesic distance from the ear (the Hair follows the scalp, see Spec.captures).
"""

from __future__ import annotations

import numpy as np

from headmodel.faps import fap_by_number

from .context import Ctx, kernel, smoothstep
from .motions import Rotation, Spec, linear

__all__ = ["face_specs", "TONGUE_ROLL_CAPTURES"]

TONGUE_ROLL_CAPTURES = [10000, 30000]
_BROWS = [(31, "4.1", "inner-up", "down"), (33, "4.3", "up", None), (35, "4.5", "extern-up", None)]


def _face(w: np.ndarray, direction) -> dict:
    return {"Face": w[:, None] * np.asarray(direction, dtype=np.float64)[None]}


def _side_label(label: str, sign: float) -> str:
    """The mirror feature point (4.1 <-> 4.2 ...): FDP pairs are odd left, even right."""
    g, n = label.split(".")
    n = int(n)
    return label if sign > 0 else f"{g}.{n + 1}"


def _brows(ctx: Ctx) -> list[Spec]:
    out = []
    for sign, side in ((1.0, "left"), (-1.0, "right")):
        for no, label, up, down in _BROWS:
            fap = fap_by_number(no + (0 if sign > 0 else 1))
            lab = _side_label(label, sign)
            pos = {"Face": ctx.unit(f"eyebrows-{side}-{up}")["Face"]}
            neg = {"Face": ctx.unit(f"eyebrows-{side}-{down}")["Face"]} if down else "mirror"
            amps = [fap.range_min, fap.range_max] if down else [fap.range_max]
            out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, pos, neg), amps))
        fap = fap_by_number(37 if sign > 0 else 38)
        lab = "4.1" if sign > 0 else "4.2"
        y = ctx.world["Face"][:, 1]
        x = ctx.world["Face"][:, 0] * sign     # 0 on the midline: the skin between the brows bunches
        w = kernel(ctx.geodesic(lab, limit=32.0), 32.0) * smoothstep(x / 12.0) * smoothstep((y - 34.0) / 16.0)
        out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, _face(w, (-sign, 0, 0))), [fap.range_max]))
    return out


def _cheeks(ctx: Ctx) -> list[Spec]:
    out = []
    lips = ctx.smooth(ctx.regions["lips"].astype(float), 3)
    for sign in (1.0, -1.0):
        fap = fap_by_number(39 if sign > 0 else 40)
        lab = "5.1" if sign > 0 else "5.2"
        w = kernel(ctx.geodesic(lab, limit=38.0), 38.0) * ctx.side(sign) * (1.0 - 0.7 * lips)
        pat = {"Face": w[:, None] * ctx.normals}
        out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, pat), [fap.range_max]))
        fap = fap_by_number(41 if sign > 0 else 42)
        lab = "5.3" if sign > 0 else "5.4"
        w = kernel(ctx.geodesic(lab, limit=32.0), 32.0) * ctx.side(sign)
        out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, _face(w, (0, 1, 0.25))), [fap.range_max]))
    return out


def _tongue(ctx: Ctx) -> list[Spec]:
    P = ctx.world["Tongue"]
    z_tip = ctx.pos["6.1"][2]
    bend = smoothstep((P[:, 2] - 85.0) / (z_tip - 85.0)) ** 1.5      # the front bends
    stretch = np.clip((P[:, 2] - P[:, 2].min()) / (z_tip - P[:, 2].min()), 0.0, 1.0)
    dorsum = kernel(np.linalg.norm(P - ctx.pos["6.2"], axis=1), 35.0)
    out = []
    for no, w, d, label in ((43, bend, (-1, 0, 0), "6.1"), (44, bend, (0, 1, 0), "6.1"),
                            (45, stretch, (0, 0, 1), "6.1"), (46, dorsum, (0, 1, 0), "6.2")):
        fap = fap_by_number(no)
        pat = {"Tongue": w[:, None] * np.asarray(d, dtype=np.float64)[None]}
        out.append(Spec(no, fap.name, linear(ctx, fap, label, pat), [fap.range_max]))
    fap = fap_by_number(47)
    xmax = np.abs(P[:, 0]).max()
    w = np.sign(P[:, 0]) * smoothstep(np.abs(P[:, 0]) / xmax)
    pivot = np.array([0.0, ctx.pos["6.2"][1] - 4.0, 0.0])
    roll = Rotation(ctx, {"Tongue": w}, pivot, np.array([0.0, 0.0, 1.0]), rate=1e-5)
    out.append(Spec(47, fap.name, roll, TONGUE_ROLL_CAPTURES))
    return out


def _head(ctx: Ctx) -> list[Spec]:
    out = []
    ones = {m: np.ones(len(P)) for m, P in ctx.world.items()}
    for no, axis in ((48, (1, 0, 0)), (49, (0, 1, 0)), (50, (0, 0, 1))):
        fap = fap_by_number(no)
        rot = Rotation(ctx, ones, ctx.pos["7.1"].copy(), np.asarray(axis, float), rate=1e-5)
        out.append(Spec(no, fap.name, rot, [fap.range_max]))
    return out


def _nose(ctx: Ctx) -> list[Spec]:
    out = []
    for sign in (1.0, -1.0):
        fap = fap_by_number(61 if sign > 0 else 62)
        lab = "9.1" if sign > 0 else "9.2"
        w = kernel(ctx.geodesic(lab, limit=18.0), 18.0) * ctx.side(sign)
        out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, _face(w, (sign, 0, 0))), [fap.range_max]))
    fap = fap_by_number(63)
    w = kernel(ctx.geodesic("9.3", limit=24.0), 24.0)
    out.append(Spec(63, fap.name, linear(ctx, fap, "9.3", _face(w, (0, 1, 0))), [fap.range_max]))
    fap = fap_by_number(64)
    w = kernel(ctx.geodesic("9.3", limit=36.0), 36.0)
    out.append(Spec(64, fap.name, linear(ctx, fap, "9.3", _face(w, (-1, 0, 0))), [fap.range_max]))
    return out


def _ears(ctx: Ctx) -> list[Spec]:
    out = []
    P = ctx.world["Face"]
    for sign in (1.0, -1.0):
        ear = ctx.regions["ears"] & (P[:, 0] * sign > 0)
        w = kernel(ctx.geodesic(np.flatnonzero(ear), limit=15.0), 15.0)
        for no, label, d in ((65, "10.1", (0, 1, 0)), (67, "10.3", (sign, 0, 0))):
            fap = fap_by_number(no + (0 if sign > 0 else 1))
            lab = _side_label(label, sign)
            out.append(Spec(fap.number, fap.name, linear(ctx, fap, lab, _face(w, d)), [fap.range_max]))
    return out


def face_specs(ctx: Ctx) -> list[Spec]:
    """Specs of FAPs 31..50 and 61..68."""
    return sorted(_brows(ctx) + _cheeks(ctx) + _tongue(ctx) + _head(ctx) + _nose(ctx) + _ears(ctx),
                  key=lambda s: s.fap)
