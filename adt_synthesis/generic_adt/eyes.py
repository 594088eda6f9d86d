"""Eyelids, eyeballs and pupils: FAPs 19..30.

- close_t / close_b eyelids: the lid turns about the horizontal axis through the eyeball
  centre (it slides over the eyeball), each Face vertex by :func:`lid_weights` (MakeHuman's
  eye-closure unit moves the whole lid fold as far as the margin, which folds the skin);
  the angle is solved per amplitude so 3.1..3.4 move exactly F * IRISD
  vertically: nonlinear, captured at 1/3, 2/3, 1 (closing) and 1/2, 1 (opening).
- yaw / pitch: the eyeball turns rigidly about its centre by F * AU (LeftEyeY / LeftEyeX
  rotation tables); thrust: it translates along +z by F * ES.
- dilate pupil: the eyeball's vertices inside the iris (found in texture space) turn away
  from the gaze axis so the pupil's texture circle grows: the pupil diameter grows by
  F * IRISD, the iris rim stays.
- The upper lid cannot rise 1080 IRISD (12.5 mm) over an eyeball of 12 mm radius: its
  opening side is captured at -300 and -600 only.  No usable range in the FAP table: captured at -170
  (pupil 1.9 mm) and +350 (pupil 7.8 mm).
"""

from __future__ import annotations

import json

import numpy as np

from headmodel.faps import fap_by_number

from .context import Ctx, kernel, smoothstep
from .motions import Linear, Rotation, Spec, linear
from .mouth import spread
from headmodel.generic import generic_dir
from headmodel.generic_build.anatomy import eye_margin
from headmodel.generic_build.head_cut import enclosed_vertices
from headmodel.makehuman.motions import rotate_weighted

__all__ = ["eye_specs", "lid_rotation", "PUPIL_RANGE"]

PUPIL_RANGE = (-170, 350)
# a lid turning up over the eyeball sphere cannot rise more than ~8 mm (0.7 IRISD0): the
# opening side is captured to -600 and extends linearly beyond
LID_OPENING_MAX = 600
LID_FALLOFF_MM = 9.0
_EYES = {1.0: ("LeftEye", "LeftEyeX"), -1.0: ("RightEye", "RightEyeX")}


def _centre(ctx: Ctx, sign: float) -> np.ndarray:
    return ctx.scene.node(_EYES[sign][1]).center.copy()


def lid_weights(ctx: Ctx, sign: float, upper: bool, radius: float = LID_FALLOFF_MM) -> np.ndarray:
    """(V_face,) rotation weight of one eyelid: 1 on its half of the lid margin loop and
    the socket inside it (so the margin strip keeps entering the eyeball), falling off
    with the geodesic distance from the margin over ``radius`` mm, times sqrt|sin phi|
    around the eye (phi in the x-y plane) so the eye corners stay."""

    P = ctx.world["Face"]
    c = _centre(ctx, sign)
    eye = ctx.world[_EYES[sign][0]]
    margin = eye_margin(P, ctx.face_quads, c, float(np.linalg.norm(eye - c, axis=1).max()))
    inside = enclosed_vertices(ctx.face_quads, margin, int(np.argmax(P[:, 1])))
    rel = P[:, :2] - c[:2]
    s = rel[:, 1] / np.maximum(np.linalg.norm(rel, axis=1), 1e-9) * (1.0 if upper else -1.0)
    half = np.clip(s, 0.0, None) ** 0.3
    m = np.asarray(margin)
    m = m[(P[m, 1] > c[1]) == upper]
    w = kernel(ctx.geodesic(m, limit=radius), radius)
    w[inside] = 1.0
    return w * half


def lid_rotation(ctx: Ctx, fap_no: int, sign: float, upper: bool) -> Rotation:
    """The eyelid FAP's motion (module doc)."""
    fap = fap_by_number(fap_no)
    label = fap.fdp
    w = lid_weights(ctx, sign, upper)
    w /= ctx.fp_motion({"Face": w[:, None]}, label)[0]               # 1 on the lid's point
    mm = ctx.unit_mm(fap.unit) * (-1.0 if upper else 1.0)
    return Rotation(ctx, {"Face": np.clip(w, 0.0, 1.0)}, _centre(ctx, sign), np.array([1.0, 0.0, 0.0]),
                    solve_on=(label, 1, mm), max_angle=1.4)


def _pupil_pattern(ctx: Ctx, sign: float, growth: float) -> dict:
    """{eye: (V, 3)} displacement making the pupil diameter ``growth`` mm larger."""

    mesh = _EYES[sign][0]
    meta = json.loads((generic_dir() / "generic_head.json").read_text())["iris"]
    uvc, uvr = np.asarray(meta["uv_centre"][mesh]), float(meta["uv_radius"])
    iris_mm = float(meta["radius_mm"][mesh])
    ifs = ctx.scene.node(mesh)
    P, c = ctx.world[mesh], _centre(ctx, sign)
    # texture coordinates per vertex (first use in tex_index order)
    tri, ttri = ifs.triangles(), ifs.tex_triangles()
    uv = np.zeros((len(P), 2))
    uv[tri.ravel()] = ifs.tex_points[ttri.ravel()]
    rho = np.linalg.norm(uv - uvc, axis=1) / uvr               # 1 on the iris rim
    rp, d = 1.0 / 3.0, 0.5 * growth / iris_mm                   # neutral pupil, radius growth
    new = np.where(rho <= rp, rho * (rp + d) / rp,
                   np.where(rho < 1.0, rp + d + (rho - rp) * (1.0 - rp - d) / (1.0 - rp), rho))
    gaze = ctx.pos["3.5" if sign > 0 else "3.6"] - c
    gaze /= np.linalg.norm(gaze)
    v = P - c
    alpha = np.arccos(np.clip((v @ gaze) / np.linalg.norm(v, axis=1), -1, 1))
    turn = np.where(rho > 1e-6, alpha * (new / np.maximum(rho, 1e-6) - 1.0), 0.0)
    turn *= (rho < 1.0) * smoothstep((1.0 - rho) * 20)            # nothing outside the iris

    axes = np.cross(gaze, v)
    n = np.linalg.norm(axes, axis=1)
    out = np.zeros_like(P)
    ok = n > 1e-9
    for i in np.flatnonzero(ok & (np.abs(turn) > 0)):           # <= ~100 iris vertices
        out[i] = rotate_weighted(P[i:i + 1], np.ones(1), c, axes[i] / n[i], turn[i])[0] - P[i]
    return {mesh: out}


def eye_specs(ctx: Ctx) -> list[Spec]:
    """Specs of FAPs 19..30."""
    out = []
    for no, sign, upper in ((19, 1.0, True), (20, -1.0, True), (21, 1.0, False), (22, -1.0, False)):
        fap = fap_by_number(no)
        opening = min(fap.range_max, LID_OPENING_MAX)
        amps = spread(fap.range_max, 3) + [-a for a in spread(opening, 2)]
        out.append(Spec(no, fap.name, lid_rotation(ctx, no, sign, upper), sorted(amps)))
    for no, sign, axis in ((23, 1.0, (0, 1, 0)), (24, -1.0, (0, 1, 0)), (25, 1.0, (1, 0, 0)), (26, -1.0, (1, 0, 0))):
        fap = fap_by_number(no)
        mesh = _EYES[sign][0]
        rot = Rotation(ctx, {mesh: np.ones(len(ctx.world[mesh]))}, _centre(ctx, sign), np.asarray(axis, float),
                       rate=1e-5)
        out.append(Spec(no, fap.name, rot, [fap.range_max]))
    for no, sign in ((27, 1.0), (28, -1.0)):
        fap = fap_by_number(no)
        mesh = _EYES[sign][0]
        pat = {mesh: np.broadcast_to([0.0, 0.0, 1.0], ctx.world[mesh].shape).copy()}
        out.append(Spec(no, fap.name, linear(ctx, fap, fap.fdp, pat), [fap.range_max]))
    for no, sign in ((29, 1.0), (30, -1.0)):
        fap = fap_by_number(no)
        mm = ctx.unit_mm(fap.unit)
        lo, hi = PUPIL_RANGE
        motion = Linear(_scale(_pupil_pattern(ctx, sign, hi * mm), 1.0 / hi),
                        _scale(_pupil_pattern(ctx, sign, lo * mm), 1.0 / -lo))
        out.append(Spec(no, fap.name, motion, [lo, hi]))
    return out


def _scale(d: dict, s: float) -> dict:
    return {m: s * v for m, v in d.items()}
