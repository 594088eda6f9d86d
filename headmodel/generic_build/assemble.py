"""Everything of the generic head except files: meshes, feature points, regions, scene."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.feature_points import FeaturePoint

from .anatomy import ear_base, mirror_map
from .fp_face import FaceContext, brow_cheek_points, chin_points, eye_points, mouth_points, nose_points
from .fp_head import ear_points, pupil_points, skull_points, teeth_points, tongue_points
from .hair import hair_cap
from .head_cut import enclosed_vertices
from .mhobj import read_target
from .parts import HeadParts, build_parts, check_axes, quad_tris
from .regions import height_over_hairline, interior_mask, nose_mask, ring_distance

__all__ = ["GenericHead", "build_head", "NOSE_TARGETS"]

NOSE_TARGETS = ("nose-scale-horiz-incr", "nose-scale-vert-incr", "nose-scale-depth-incr")
EYELID_RINGS = 8


@dataclass
class GenericHead:
    parts: HeadParts
    hair: tuple[np.ndarray, np.ndarray, np.ndarray]     # cap points, quads, Face vertex of each
    points: dict[str, FeaturePoint]
    fixed: dict[str, list[float]]                        # free 3D feature points (7.1)
    regions: dict[str, np.ndarray]                       # (V,) bool over Face vertices


def _ear_box(origin):
    # lateral ear zone of hm08 (decimetre box 6.7..7.7 up, -0.3..0.8 forward, |x| > 0.55),
    # in model mm
    return ((670 - origin[1], 770 - origin[1]), (-30 - origin[2], 80 - origin[2]), 55.0)


def build_head(mh: Path) -> GenericHead:
    """All geometry and tables of the generic head from the MakeHuman assets in ``mh``."""
    mh = Path(mh)
    p = build_parts(mh)
    check_axes(p)
    face = p.face
    P, Fq = face.points, face.faces
    T = quad_tris(Fq)
    n = len(P)
    origin = -p.M[:3, 3]
    # mirror pairs from the unadjusted hm08 (exactly symmetric)
    mirror = mirror_map(p.base.vertices[face.base_index] * 100.0 - origin)
    if (mirror < 0).any():
        raise ValueError("hm08 head is not mirror-symmetric")
    top = int(np.argmax(P[:, 1]))
    ctx = FaceContext(P, Fq, T, mirror, p.eyes)

    left_base = ear_base(P, Fq, 1.0, _ear_box(origin))
    right_base = [int(mirror[v]) for v in left_base]
    ear_l = enclosed_vertices(Fq, left_base, top)
    ear_r = enclosed_vertices(Fq, right_base, top)
    ears = np.zeros(n, bool)
    ears[ear_l] = ears[ear_r] = True
    interior = interior_mask(n, Fq, [p.loops["contact"], p.loops["eye-left"], p.loops["eye-right"]], top)

    nose = nose_mask(n, face.base_index, [read_target(mh / "targets" / "nose" / f"{t}.target")
                                          for t in NOSE_TARGETS]) & ~interior
    fp = mouth_points(ctx, p.loops["contact"], p.loops["vermilion"])
    fp.update(nose_points(ctx, fp, nose))
    margins = {"left": p.loops["eye-left"], "right": p.loops["eye-right"]}
    lid_d = {}
    for side, m in margins.items():
        d = ring_distance(n, Fq, m)
        d[interior] = np.inf
        lid_d[side] = d
    fp.update(eye_points(ctx, margins))
    fp.update(brow_cheek_points(ctx, fp))
    fp.update(ear_points(P, ear_l, left_base, mirror))
    fp.update(chin_points(ctx, fp))
    fp.update(teeth_points(p.helpers["UpperTeeth"].points, p.helpers["LowerTeeth"].points))
    tongue = p.helpers["Tongue"].points
    fp.update(tongue_points(tongue, mirror_map(tongue)))
    fp.update(pupil_points(p.eyes))

    pos = lambda k: ctx.position(fp[k])
    y_glabella = 0.5 * (pos("4.1")[1] + pos("4.2")[1])
    y_trichion = y_glabella + (y_glabella - pos("9.15")[1])
    centre_z = float(P[left_base, 2].mean())
    height = height_over_hairline(P, centre_z, y_trichion, pos("10.1")[1], pos("10.5")[1])
    scalp = (height > 0) & ~ears & ~interior
    cap, cap_faces, cap_of_face = hair_cap(P, Fq, T, height, ears | interior)
    fp.update(skull_points(P, scalp, cap_of_face, 0.0, mirror))

    regions = _regions(p, ctx, fp, ears=ears, interior=interior, scalp=scalp, nose=nose, lid_d=lid_d,
                       left_base=left_base)
    return GenericHead(p, (cap, cap_faces, cap_of_face), fp, {"7.1": [float(x) for x in p.joints["head"]]},
                       regions)


def _regions(p, ctx, fp, *, ears, interior, scalp, nose, lid_d, left_base):
    P, Fq = p.face.points, p.face.faces
    n = len(P)
    pos = lambda k: ctx.position(fp[k])
    a, b, c = pos("2.1"), pos("2.13"), pos("2.14")
    normal = np.cross(b - a, c - a)
    normal *= np.sign(normal[1])
    neck = (((P - a) @ normal) < 0) & ~scalp & ~interior
    k_verm = next(i for i, r in enumerate(p.mouth_rings) if r == p.loops["vermilion"])
    lips = (ring_distance(n, Fq, p.loops["contact"]) <= k_verm) & ~interior
    eyelids = ((lid_d["left"] <= EYELID_RINGS) | (lid_d["right"] <= EYELID_RINGS)) & ~interior
    z_ear_front = float(P[left_base, 2].max())
    face = ~scalp & ~neck & ~ears & ~interior & (P[:, 2] > z_ear_front)
    y_brow = max(pos("4.3")[1], pos("4.4")[1])
    forehead = face & (P[:, 1] > y_brow + 3.0) & ~eyelids
    bridge = nose & (P[:, 1] > pos("9.12")[1])
    rigid = forehead | bridge | ears
    return {"face": face, "lips": lips, "eyelids": eyelids, "ears": ears, "scalp": scalp,
            "neck": neck, "nose": nose, "rigid": rigid, "interior": interior}
