"""The generic head's meshes in model coordinates, with the neutral-face corrections.

Model coordinates: millimetres, MakeHuman's axes (already MPEG-4's: y up, the face
looking along +z, +x the face's own left; checked in :func:`check_axes`), origin at
feature point 7.1 (the top of the spine, MakeHuman's ``joint-head``), so that
``model = 100 * base - 100 * joint_head``.  x = 0 is hm08's symmetry plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from headmodel.scenegraph import triangulate

from .anatomy import eye_margin, mouth_loops
from .eyeballs import Eyeball, build_eyeballs
from .head_cut import SubMesh, cut_head, neck_loop, submesh
from .lids import lid_weights, shift_lids
from .lips import close_lips
from .mhobj import BaseMesh, joint_position, read_base_obj
from .neutral import RayScene, TargetSet, lid_gaps, solve_weights

__all__ = ["HeadParts", "build_parts", "check_axes", "quad_tris", "LIP_GOAL_MM"]

LIP_GOAL_MM = 0.0         # lips in contact: the inner lip contour closed on the midline
LIP_TARGET = "mouth-parling"


def quad_tris(faces: np.ndarray) -> np.ndarray:
    """(F, 4) quads -> (2F, 3) triangles, exactly as IndexedFaceSet.triangles() cuts them."""
    return triangulate(np.full(len(faces), faces.shape[1]), faces.reshape(-1))


@dataclass
class HeadParts:
    base: BaseMesh
    M: np.ndarray                       # (4, 4) base decimetres -> model mm
    face: SubMesh
    eyes: dict[str, Eyeball]
    helpers: dict[str, SubMesh]         # UpperTeeth, LowerTeeth, Tongue
    joints: dict[str, np.ndarray]       # model mm: head (7.1), jaw, mouth, l-eye, r-eye
    loops: dict[str, list[int]]         # Face-local loops: neck, contact, vermilion, eye-l, eye-r
    mouth_rings: list[list[int]]
    lid_w: dict[str, tuple[np.ndarray, np.ndarray]]
    neutral: dict = field(default_factory=dict)


def _to_model(M, V):
    return V @ M[:3, :3].T + M[:3, 3]


def _lip_gap(face_pts, contact):
    up, lo = sorted((i for i in contact if abs(face_pts[i, 0]) < 1e-6), key=lambda i: -face_pts[i, 1])
    return float(face_pts[up, 1] - face_pts[lo, 1])


def _lip_gaps_along(face_pts, contact, mirror_x=True):
    """Gap (mm) between the upper and lower halves of the contact loop at every upper vertex."""
    L = np.asarray(contact)
    P = face_pts[L]
    xs = P[:, 0]
    left, right = int(np.argmax(xs)), int(np.argmin(xs))
    n = len(L)
    a = [(left + k) % n for k in range(((right - left) % n) + 1)]
    b = [(right + k) % n for k in range(((left - right) % n) + 1)]
    upper, lower = (a, b) if P[a, 1].mean() > P[b, 1].mean() else (b, a)
    gaps = [P[i, 1] - np.interp(P[i, 0], *zip(*sorted((P[j, 0], P[j, 1]) for j in lower)))
            for i in upper[1:-1]]
    return np.array(gaps)


def build_parts(mh: Path, eye_proxy: str = "high-poly") -> HeadParts:
    """Read the MakeHuman assets in ``mh`` and make every mesh of the generic head."""
    mh = Path(mh)
    base = read_base_obj(mh / "3dobjs" / "base.obj")
    origin = 100.0 * joint_position(base, "head")
    M = np.diag([100.0, 100.0, 100.0, 1.0])
    M[:3, 3] = -origin
    loop = neck_loop(base)
    head_faces = cut_head(base, loop)
    face = submesh(base, head_faces)
    P0 = _to_model(M, face.points)
    rings = mouth_loops(P0, face.faces, (640 - origin[1], 690 - origin[1]), 100 - origin[2])
    contact = rings["contact"]
    neutral = {"lip_gap_before_mm": _lip_gap(P0, contact),
               "lip_gap_max_before_mm": float(_lip_gaps_along(P0, contact).max())}

    # lips: MakeHuman's parting unit, negative, closes the inner lip contour
    units = TargetSet.read(mh / "targets" / "expression" / "units" / "caucasian", [LIP_TARGET])
    def lip(w):
        V = units.apply(base.vertices, {LIP_TARGET: float(w[0])})
        return [_lip_gap(_to_model(M, V[face.base_index]), contact)]
    w_lip, _ = solve_weights(lip, [LIP_TARGET], np.array([LIP_GOAL_MM]), iters=4, h=0.05)
    Vdm = units.apply(base.vertices, {LIP_TARGET: float(w_lip[0])})
    Vmm = _to_model(M, Vdm)
    face.points = close_lips(Vmm[face.base_index], face.faces, contact, LIP_GOAL_MM)
    neutral.update(lip_target=LIP_TARGET, lip_target_weight=float(w_lip[0]),
                   lip_gap_after_mm=_lip_gap(face.points, contact),
                   lip_gap_max_after_mm=float(_lip_gaps_along(face.points, contact).max()),
                   lip_gap_min_after_mm=float(_lip_gaps_along(face.points, contact).min()))

    joints = {k: 100.0 * joint_position(base, j) - origin
              for k, j in (("head", "head"), ("jaw", "jaw"), ("mouth", "mouth"), ("l-eye", "l-eye"),
                          ("r-eye", "r-eye"))}
    eyes = build_eyeballs(mh / "eyes" / eye_proxy, Vmm, {"left": joints["l-eye"], "right": joints["r-eye"]})

    # lids: shift to tangency with the iris (same shift both sides: hm08 is symmetric)
    top = int(np.argmax(face.points[:, 1]))
    T = quad_tris(face.faces)
    margins, lid_w = {}, {}
    for side in ("left", "right"):
        e = eyes[side]
        r = float(np.linalg.norm(e.points - e.centre, axis=1).max())
        margins[side] = eye_margin(face.points, face.faces, e.centre, r)
        lid_w[side] = lid_weights(face.points, face.faces, margins[side], e.centre, top)
    P1 = face.points.copy()

    def lids(shift, P=None):
        P = P1.copy() if P is None else P
        for side in ("left", "right"):
            P = shift_lids(P, *lid_w[side], float(shift[0]), float(shift[1]))
        return P

    def gaps(shift):
        P = lids(shift)
        g = []
        for side in ("left", "right"):
            e = eyes[side]
            rs = RayScene({"Face": (P, T), "eye": (e.points, quad_tris(e.faces))})
            m = lid_gaps(rs, "eye", e.pupil, e.iris_radius)
            g.append([m["upper_gap"], m["lower_gap"]])
        return np.mean(g, axis=0)

    shift, hist = solve_weights(gaps, ["upper", "lower"], np.zeros(2), iters=6, h=0.2)
    face.points = lids(shift)
    neutral.update(lid_gap_before_mm={"upper": float(hist[0][0]), "lower": float(hist[0][1])},
                   lid_gap_after_mm={"upper": float(hist[-1][0]), "lower": float(hist[-1][1])},
                   lid_shift_mm={"upper": float(shift[0]), "lower": float(shift[1])},
                   iris_diameter_mm=float(2 * np.mean([e.iris_radius for e in eyes.values()])))

    helpers = {}
    for name, group in (("UpperTeeth", "helper-upper-teeth"), ("LowerTeeth", "helper-lower-teeth"),
                        ("Tongue", "helper-tongue")):
        sm = submesh(base, base.group_faces(group), with_uv=False)
        sm.points = Vmm[sm.base_index]
        helpers[name] = sm
    neutral.update(_close_teeth(helpers))
    neutral.update(_place_tongue(helpers))
    loops = {"neck": [int(np.searchsorted(face.base_index, v)) for v in loop], "contact": contact,
             "vermilion": rings["vermilion"], "eye-left": margins["left"], "eye-right": margins["right"]}
    return HeadParts(base, M, face, eyes, helpers, joints, loops, rings["rings"], lid_w, neutral)


def _close_teeth(helpers) -> dict:
    """Neutral bite: the lower teeth moved up so the incisal edges (9.11 onto 9.10) meet."""
    from .fp_head import teeth_points

    up, lo = helpers["UpperTeeth"].points, helpers["LowerTeeth"].points
    tp = teeth_points(up, lo)
    gap = float(up[tp["9.10"].vertex, 1] - lo[tp["9.11"].vertex, 1])
    helpers["LowerTeeth"].points = lo + np.array([0.0, gap, 0.0])
    return {"incisal_gap_before_mm": gap, "incisal_gap_after_mm": 0.0}


TONGUE_CLEARANCE_MM = 1.5


def _place_tongue(helpers) -> dict:
    """Neutral tongue: its tip just behind the boundary of the upper and lower incisors.

    hm08's tongue lies 7.5 mm behind the teeth; it is moved (rigidly) so that its tip
    (6.1) sits TONGUE_CLEARANCE_MM behind the midpoint of the incisal edges (9.10, 9.11).
    """
    from .fp_head import teeth_points, tongue_points

    tp = teeth_points(helpers["UpperTeeth"].points, helpers["LowerTeeth"].points)
    edge = 0.5 * (helpers["UpperTeeth"].points[tp["9.10"].vertex] + helpers["LowerTeeth"].points[tp["9.11"].vertex])
    tongue = helpers["Tongue"]
    tip = tongue.points[tongue_points(tongue.points, np.full(len(tongue.points), -1))["6.1"].vertex]
    shift = edge - np.array([0.0, 0.0, TONGUE_CLEARANCE_MM]) - tip
    shift[0] = 0.0
    tongue.points = tongue.points + shift
    return {"tongue_tip_to_teeth_before_mm": float(np.linalg.norm(edge - tip)),
            "tongue_shift_mm": shift.tolist(), "tongue_tip_to_teeth_after_mm": TONGUE_CLEARANCE_MM}


def check_axes(parts: HeadParts) -> None:
    """Refuse a head whose axes are not MPEG-4's (nose tip max z, left eye at +x, top up)."""
    P = parts.face.points
    tip = int(np.argmax(P[:, 2]))
    if abs(P[tip, 0]) > 1e-6 or parts.eyes["left"].centre[0] <= 0 or P[:, 1].max() < parts.joints["l-eye"][1]:
        raise ValueError("MakeHuman head is not in MPEG-4 axes (y up, +z forward, +x left)")
