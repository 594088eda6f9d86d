"""Ground-truth expressions of a synthetic subject: exact meshes at any FAP amplitude.

:func:`build_expressions` prepares, for one subject (its truth neutral and identity info),
the motions of :data:`MOTION_TABLE` (see :mod:`synth.motions` for the kinds):

- open_jaw: the jaw skin, lower teeth and tongue turn about the jaw joint (MakeHuman's
  ``joint-mouth``, on the axis through both condyles), each skin vertex by the weight the
  ``mouth-open`` unit gives it, so the chin moves on an arc;
- close_t_l/r_eyelid: the upper lid turns about the horizontal axis through the eyeball
  centre, weights from ``eye-*-closure`` (upper half only): the lid slides over the eyeball;
- yaw/pitch_l/r_eyeball: the eyeball mesh turns rigidly about its centre, a * 1e-5 rad;
- lips, lip corners, eyebrows: MakeHuman expression units (left/right halves of the
  symmetric mouth units cut by a smooth midline mask), a different unit for each sign where
  the FAP is bidirectional; raise_*_cornerlip accelerates (g(t) = t**1.5): a smile;
- lift_l/r_cheek: a smooth Gaussian patch around feature point 5.3/5.4 lifting and a little
  forward (no MakeHuman unit lifts the cheek alone);
- expression 'joy' (intensity 0..63) and viseme 'aa': sums of the above.

Feature-point normalisation (motions module) makes every motion honour the FAP's unit,
direction and usable range for this subject's FAPU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.makehuman.assets import base_groups, expression_unit
from headmodel.makehuman.motions import CompositeMotion, FPRef, RotationMotion, UnitMotion
from headmodel.faps import fap_by_number, fap_number
from headmodel.feature_points import fapu_from_points, feature_point_positions
from headmodel.makehuman.assets import N_BASE
from headmodel.makehuman.deform import apply_world_points, world_meshes
from headmodel.makehuman.motions import MAX_SPREAD

__all__ = ["ExpressionModel", "build_expressions", "trajectory", "trajectory_points", "MOTION_TABLE",
           "capture_range", "motion_key"]

AU = 1e-5
# name: (kind, feature point, axis, sign, spec); left/right variants are made by _sided
MOTION_TABLE = {
    "open_jaw": ("jaw", "2.1", 1, -1.0, {}),
    "lower_t_midlip": ("unit", "2.2", 1, -1.0, {"pos": [{"mouth-elevation": -1.0}, {"mouth-depression-retraction": 1.0}],
                                                "neg": [{"mouth-elevation": 1.0}, {"mouth-eversion": 1.0}]}),
    "raise_b_midlip": ("unit", "2.3", 1, 1.0, {"pos": [{"mouth-eversion": 1.0}, {"mouth-elevation": 1.0}],
                                               "neg": [{"mouth-depression-retraction": 1.0}, {"mouth-elevation": -1.0}]}),
    "stretch_l_cornerlip": ("unit", "2.4", 0, 1.0, {"pos": {"patch": (1.0, 0.1, -0.4)}, "neg": {"mouth-pursing": 1.0},
                                                    "side": "l"}),
    "stretch_r_cornerlip": ("unit", "2.5", 0, -1.0, {"pos": {"patch": (-1.0, 0.1, -0.4)}, "neg": {"mouth-pursing": 1.0},
                                                     "side": "r"}),
    "raise_l_cornerlip": ("unit", "2.4", 1, 1.0, {"pos": {"mouth-corner-puller": 1.0},
                                                  "neg": {"mouth-depression": 1.0}, "side": "l", "power": 1.5}),
    "raise_r_cornerlip": ("unit", "2.5", 1, 1.0, {"pos": {"mouth-corner-puller": 1.0},
                                                  "neg": {"mouth-depression": 1.0}, "side": "r", "power": 1.5}),
    "close_t_l_eyelid": ("lid", "3.1", 1, -1.0, {"unit": "eye-left-closure", "eye": "l"}),
    "close_t_r_eyelid": ("lid", "3.2", 1, -1.0, {"unit": "eye-right-closure", "eye": "r"}),
    "yaw_l_eyeball": ("eyeball", "3.5", 0, 1.0, {"eye": "l", "axis": (0.0, 1.0, 0.0)}),
    "yaw_r_eyeball": ("eyeball", "3.6", 0, 1.0, {"eye": "r", "axis": (0.0, 1.0, 0.0)}),
    "pitch_l_eyeball": ("eyeball", "3.5", 1, -1.0, {"eye": "l", "axis": (1.0, 0.0, 0.0)}),
    "pitch_r_eyeball": ("eyeball", "3.6", 1, -1.0, {"eye": "r", "axis": (1.0, 0.0, 0.0)}),
    "raise_l_i_eyebrow": ("unit", "4.1", 1, 1.0, {"pos": {"eyebrows-left-inner-up": 1.0}, "neg": {"eyebrows-left-down": 1.0}}),
    "raise_r_i_eyebrow": ("unit", "4.2", 1, 1.0, {"pos": {"eyebrows-right-inner-up": 1.0}, "neg": {"eyebrows-right-down": 1.0}}),
    "raise_l_m_eyebrow": ("unit", "4.3", 1, 1.0, {"pos": {"eyebrows-left-up": 1.0}, "neg": {"eyebrows-left-up": -1.0}}),
    "raise_r_m_eyebrow": ("unit", "4.4", 1, 1.0, {"pos": {"eyebrows-right-up": 1.0}, "neg": {"eyebrows-right-up": -1.0}}),
    "raise_l_o_eyebrow": ("unit", "4.5", 1, 1.0, {"pos": {"eyebrows-left-extern-up": 1.0},
                                                  "neg": {"eyebrows-left-extern-up": -1.0}}),
    "raise_r_o_eyebrow": ("unit", "4.6", 1, 1.0, {"pos": {"eyebrows-right-extern-up": 1.0},
                                                  "neg": {"eyebrows-right-extern-up": -1.0}}),
    "lift_l_cheek": ("unit", "5.3", 1, 1.0, {"pos": {"patch": (0.0, 1.0, 0.25)}, "neg": {"patch": (0.0, -1.0, 0.1)},
                                             "sigma": ("ES0", 0.45), "side": "l"}),
    "lift_r_cheek": ("unit", "5.4", 1, 1.0, {"pos": {"patch": (0.0, 1.0, 0.25)}, "neg": {"patch": (0.0, -1.0, 0.1)},
                                             "sigma": ("ES0", 0.45), "side": "r"}),
}
# capture ranges (FAP units): the table's usable ranges are animation limits (an eyebrow
# raised by 900 ENS is 45 mm); these are the poses a real face reaches
CAPTURE_RANGES = {"open_jaw": (0, 1080), "lower_t_midlip": (-300, 150), "raise_b_midlip": (-400, 200),
                  "stretch_l_cornerlip": (-150, 180), "stretch_r_cornerlip": (-150, 180),
                  "raise_l_cornerlip": (-200, 500), "raise_r_cornerlip": (-200, 500),
                  "close_t_l_eyelid": (-300, 1024), "close_t_r_eyelid": (-300, 1024),
                  "yaw_l_eyeball": (-50000, 50000), "yaw_r_eyeball": (-50000, 50000),
                  "pitch_l_eyeball": (-30000, 30000), "pitch_r_eyeball": (-30000, 30000),
                  "raise_l_i_eyebrow": (-150, 200), "raise_r_i_eyebrow": (-150, 200),
                  "raise_l_m_eyebrow": (-150, 200), "raise_r_m_eyebrow": (-150, 200),
                  "raise_l_o_eyebrow": (-150, 200), "raise_r_o_eyebrow": (-150, 200),
                  "lift_l_cheek": (0, 150), "lift_r_cheek": (0, 150)}
COMPOSITES = {
    "joy": [("raise_l_cornerlip", 0.8, 1.0), ("raise_r_cornerlip", 0.8, 1.0), ("stretch_l_cornerlip", 0.5, 1.0),
            ("stretch_r_cornerlip", 0.5, 1.0), ("lift_l_cheek", 0.5, 1.3), ("lift_r_cheek", 0.5, 1.3),
            ("close_t_l_eyelid", 0.12, 2.0), ("close_t_r_eyelid", 0.12, 2.0)],
    "aa": [("open_jaw", 0.55, 1.0), ("lower_t_midlip", -0.3, 1.0)],
}


def motion_key(kind: str, name: str) -> str:
    """Key of a motion: the FAP name for kind 'fap', else 'expression:joy' / 'viseme:aa'."""
    return name if kind == "fap" else f"{kind}:{name}"


def capture_range(name: str) -> tuple[float, float]:
    """(a_min, a_max) FAP units the synthetic captures cover (:data:`CAPTURE_RANGES`)."""
    if name not in CAPTURE_RANGES:
        raise KeyError(f"no synthetic motion for {name!r} (have: {', '.join(sorted(CAPTURE_RANGES))})")
    lo, hi = CAPTURE_RANGES[name]
    return float(lo), float(hi)


@dataclass
class ExpressionModel:
    """One subject's motions. world0 {mesh: (V, 3)} neutral world points; fapu {U0: mm};
    motions {key: motion}; scene the neutral truth Scene."""

    scene: object
    world0: dict
    fapu: dict
    motions: dict


@dataclass(frozen=True)
class _Subject:
    """What every motion of one subject is built from (see build_expressions): truth neutral
    Scene, generic head, its feature points, FAPU, neutral world points, MakeHuman root, identity
    scale, side(which) -> left/right mask or None, eyeball centres {"l", "r"}, identity info."""

    scene: object
    generic: object
    fps: dict
    fapu: dict
    world0: dict
    root: str
    scale: np.ndarray
    side: object
    eye_c: dict
    info: dict


def _fp_ref(fp, scene) -> FPRef:
    if fp.vertex is not None:
        return FPRef(fp.node, np.array([fp.vertex]), np.array([1.0]))
    tri = scene.node(fp.node).triangles()[fp.triangle]
    return FPRef(fp.node, np.asarray(tri), np.asarray(fp.bary, dtype=np.float64))


def _pattern(generic, root: str, units: dict, scale: np.ndarray, side_mask, patch_at=None) -> dict:
    """{mesh: (V, 3) mm} of a weighted sum of expression units (eyes never move).

    units: {unit name: weight}; the entry 'patch': direction (3,) adds a Gaussian patch of
    skin moving along direction, ``patch_at`` = (centre (3,), sigma mm, Face world points).
    """

    D = np.zeros((N_BASE, 3))
    for name, w in units.items():
        if name == "patch":
            continue
        idx, off = expression_unit(root, name)
        np.add.at(D, idx, w * off)
    D = (D @ generic.makehuman_to_model[:3, :3].T) * scale
    out = {}
    for mesh, idx in generic.makehuman_index.items():
        if mesh in generic.eye_meshes:
            continue
        d = np.where((idx >= 0)[:, None], D[np.maximum(idx, 0)], 0.0)
        if "patch" in units and mesh == generic.face:
            c, sigma, P = patch_at
            w = np.exp(-((P - c) ** 2).sum(axis=1) / (2 * sigma ** 2))
            d = d + np.where(w > 1e-4, w, 0.0)[:, None] * np.asarray(units["patch"], dtype=np.float64)
        if side_mask is not None:
            d = d * side_mask(mesh)[:, None]
        if np.abs(d).max() > 0:
            out[mesh] = d
    return out


def _choose(fp: FPRef, axis: int, direction: float, patterns: list) -> dict:
    """The first pattern that moves the feature point the right way along ``axis`` and no
    vertex more than MAX_SPREAD times as far (alternatives guard against a feature point
    sitting on the other side of a lip contact than its label says)."""

    for pat in patterns:
        if fp.mesh not in pat:
            continue
        d = (fp.weights @ pat[fp.mesh][fp.vertices])[axis] * direction
        peak = max(np.abs(v).max() for v in pat.values())
        if d > 0.05 and peak <= MAX_SPREAD * d:
            return pat
    return patterns[0] if patterns else {}


def build_expressions(truth_scene, generic, info: dict, names=None) -> ExpressionModel:
    """The motions of one subject (truth neutral ``truth_scene``, identity ``info``).

    names : FAP names / 'expression:joy' / 'viseme:aa' to build (default: all)
    """

    world0 = world_meshes(truth_scene)
    fps = generic.feature_points
    fapu = fapu_from_points(feature_point_positions(truth_scene, fps))
    root = str(generic.makehuman_root)
    scale = np.asarray(info["scale"])
    x0 = float(np.asarray(info["origin"])[0])
    eye_c = {"l": np.asarray(info["eye_centers"][generic.eye_meshes[0]]),
             "r": np.asarray(info["eye_centers"][generic.eye_meshes[1]])}

    def side(which):
        if which is None:
            return None
        sgn = 1.0 if which == "l" else -1.0
        return lambda mesh: 1.0 / (1.0 + np.exp(-sgn * (world0[mesh][:, 0] - x0) / 2.5))

    wanted = set(names) if names is not None else None
    need = set(MOTION_TABLE)
    if wanted is not None:
        need = {n for n in wanted if n in MOTION_TABLE}
        for key in wanted - need:
            need |= {p for p, _, _ in COMPOSITES[key.split(":", 1)[1]]}
    subject = _Subject(truth_scene, generic, fps, fapu, world0, root, scale, side, eye_c, info)
    motions = {}
    for name in sorted(need):
        try:
            motions[name] = _motion(name, subject)
        except ValueError as e:
            raise ValueError(f"{name}: {e}") from None
    for cname, parts in COMPOSITES.items():
        key = ("viseme:" if cname == "aa" else "expression:") + cname
        if wanted is None or key in wanted:
            motions[key] = CompositeMotion([(motions[p], frac * (capture_range(p)[1] if frac > 0 else
                                                                  -capture_range(p)[0]), pw)
                                            for p, frac, pw in parts])
    return ExpressionModel(truth_scene, world0, fapu, motions)


def _motion(name, subject: _Subject):
    truth_scene, generic, fps, fapu, world0 = subject.scene, subject.generic, subject.fps, subject.fapu, subject.world0
    root, scale, side, eye_c, info = subject.root, subject.scale, subject.side, subject.eye_c, subject.info
    kind, fpl, axis, sign, spec = MOTION_TABLE[name]
    fp = _fp_ref(fps[fpl], truth_scene)
    f = fap_by_number(fap_number(name))
    unit_mm = fapu.get(f.fapu, 1.0) / 1024.0 if f.fapu else AU
    a_min, a_max = capture_range(name)
    if kind == "unit":
        fu, k = spec.get("sigma", ("MW0", 0.3))
        at = (fp.position(world0), k * fapu[fu], world0[generic.face])
        pats = []
        for key, amp in (("pos", a_max), ("neg", a_min)):
            cands = spec.get(key)
            cands = [cands] if isinstance(cands, dict) else (cands or [])
            pats.append(_choose(fp, axis, sign * np.sign(amp),
                                [_pattern(generic, root, c, scale, side(spec.get("side")), at) for c in cands])
                        if cands and amp != 0 else None)
        return UnitMotion(fp, axis, sign, unit_mm, a_max, a_min, pats[0] or {}, pats[1], spec.get("power", 1.0))
    if kind == "jaw":
        return _jaw(fp, axis, sign, unit_mm, world0, generic, root, info)
    if kind == "lid":
        return _lid(fp, axis, sign, unit_mm, world0, generic, root, eye_c[spec["eye"]], spec.get("unit"))
    eye = generic.eye_meshes[0 if spec["eye"] == "l" else 1]
    return RotationMotion(fp, axis, sign, unit_mm, eye_c[spec["eye"]], np.asarray(spec["axis"]),
                          {eye: np.ones(len(world0[eye]))}, angle_per_unit=AU)


def _face_magnitude(generic, root: str, unit: str) -> np.ndarray:
    """(V_face,) displacement length (dm) of an expression unit at each Face vertex."""
    idx, off = expression_unit(root, unit)
    face_idx = generic.makehuman_index[generic.face]
    lookup = np.zeros(int(max(idx.max(), face_idx.max())) + 1)
    lookup[idx] = np.linalg.norm(off, axis=1)
    return np.where(face_idx >= 0, lookup[np.maximum(face_idx, 0)], 0.0)


# condyle glide while the jaw opens (mm per radian): forward and a little down, as the condyle
# slides onto the articular eminence; without it a hinge drives the chin back more than down
JAW_GLIDE = np.array([0.0, -10.0, 45.0])


def _jaw(fp, axis, sign, unit_mm, world0, generic, root, info) -> RotationMotion:
    mag = _face_magnitude(generic, root, "mouth-open")
    ref = fp.weights @ mag[fp.vertices]
    weights = {generic.face: np.clip(mag / max(ref, 1e-12), 0.0, 1.0)}
    groups = base_groups(root)
    lower = np.concatenate([groups.get("helper-lower-teeth", np.zeros(0, np.int64)),
                            groups.get("helper-tongue", np.zeros(0, np.int64))])
    for mesh, mi in generic.makehuman_index.items():
        if mesh != generic.face and mesh not in generic.eye_meshes:
            w = np.isin(mi, lower).astype(np.float64)
            if w.any():
                weights[mesh] = w
    pivot = np.asarray(info["joints"]["mouth"])
    return RotationMotion(fp, axis, sign, unit_mm, pivot, np.array([1.0, 0.0, 0.0]), weights, max_angle=0.8,
                          glide=JAW_GLIDE * float(np.mean(info["scale"])))


def _lid(fp, axis, sign, unit_mm, world0, generic, root, centre, unit) -> RotationMotion:
    """Upper-lid weights: 1 at the margin's middle, fading towards the eye corners (|sin phi|
    about the eye centre), upwards over 12 mm to the brow, and outside the orbit."""
    P = world0[generic.face]
    rel = P - centre
    h = rel[:, 1] - (fp.position(world0) - centre)[1]
    r = np.hypot(rel[:, 0], rel[:, 1])
    corner = np.abs(rel[:, 1]) / np.maximum(r, 1e-9)
    w = (_smooth(rel[:, 1] / 2.0) * (1.0 - _smooth(h / 12.0)) * corner
         * (1.0 - _smooth((r - 18.0) / 6.0)) * (rel[:, 2] > 0))
    return RotationMotion(fp, axis, sign, unit_mm, centre, np.array([1.0, 0.0, 0.0]), {generic.face: w},
                          max_angle=1.4)


def _smooth(t: np.ndarray) -> np.ndarray:
    """Smoothstep from 0 (t <= 0) to 1 (t >= 1)."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def trajectory_points(model: ExpressionModel, key: str, amplitude: float) -> dict:
    """{mesh: (V, 3) world points} of the subject at ``amplitude`` of motion ``key``."""
    if key not in model.motions:
        raise KeyError(f"no motion {key!r} (have: {', '.join(sorted(model.motions))})")
    disp = model.motions[key].displacement(float(amplitude), model.world0)
    return {m: P + disp[m] if m in disp else P.copy() for m, P in model.world0.items()}


def trajectory(model: ExpressionModel, key: str, amplitude: float):
    """The exact truth Scene at ``amplitude`` (FAP units; intensity for 'expression:'/'viseme:')."""

    return apply_world_points(model.scene, trajectory_points(model, key, amplitude))
