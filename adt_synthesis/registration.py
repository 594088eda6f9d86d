"""Registering expression captures to the fitted neutral: every capture becomes local points
per IndexedFaceSet of the neutral, in the neutral's vertex order.

- A same-topology export (OBJ, PLY, VRML written from the model, or from the generic head)
  is compared directly, after checking that its topology really is the model's: same node
  names, vertex counts and polygons.  Exports made from another neutral of the same
  topology (a synthetic subject's own truth, say) are measured against that neutral when
  the subject supplies it (``reference``), so the fit error is not mistaken for motion.
- A scan is aligned rigidly on the regions an expression does not move (forehead, nose
  bridge, ears) with robust point-to-plane ICP, then registered non-rigidly: from the
  generic motion of the captured parameter fitted to the scan (a small family of generic
  tables at free amplitudes, :mod:`adt_synthesis.prior_fit`; the rigid pose is then refined
  with it over the whole face, since an expression may move the "still" regions too),
  corrected along the normals
  and, on a coloured scan, slid along the surface where the colours say the skin went
  (:mod:`adt_synthesis.color_slide`, kept only when it lowers the scan-side loss), or with
  the same non-rigid ICP as the neutral fit (landmarks as constraints when given) when the
  normal correction leaves the scan far off.  Last, where the family put a part elsewhere
  than the capture shows (a jaw about another pivot), that part is put on the scan rigidly
  and the face follows (:mod:`adt_synthesis.capture_rest`), kept when the scan is nearer;
  with the coloured neutral scan the texture then slides the skin along the surface
  (:mod:`adt_synthesis.texture_flow`) and judges the two candidates again, by where their
  skin lands on the capture's texture.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adt_synthesis._scan_steps import (WORK_VOXEL_MM, capture_coverage, carried_points, fitted_prior, marked,
                                      normal_correction, rested, scan_to_fit, textured)
from adt_synthesis.capture_pose import still_region_pose
from adt_synthesis.prior_fit import MotionPrior
from adt_synthesis.skin_marks import MarkOptions
from adt_synthesis.texture_flow import TextureFlowOptions
from fitting.nonrigid.nricp import NricpResult, nricp
from headmodel.errors import InputError
from headmodel.scenegraph import Scene
from headmodel.surface_distance import point_to_surface
from headmodel.options import with_changes
from adt_synthesis.color_slide import color_slides
from fitting.rigid import invert, transform_normals, transform_points
from fitting.scan.cleaning import clean_scan, working_cloud
from fitting.scan.color_match import normalise_colors
from fitting.scan.fit_scan import COLOR_WEIGHT_MM
from headmodel.formats import read_scene

__all__ = ["RegistrationOptions", "Registered", "read_export", "check_topology", "register_export", "register_scan", "SCAN_SCHEDULE"]

# from the neutral, an expression is a small deformation: start softer than a neutral fit
SCAN_SCHEDULE = ((20.0, 10.0, 3), (6.0, 6.0, 3), (2.0, 4.0, 3), (0.8, 3.0, 3))
# smoothing of the normal correction (edge weight against a data weight ~1 per vertex): the
# capture and the neutral scan carry independent depth noise (0.2 mm on the synthetic
# scanner), and what the correction copies of it is error on still skin.  Measured on
# synth_0005: pitch_l_eyeball_30000 (no skin motion) 0.17 mm mean error at 1, 0.13 at 4,
# 0.11 at 12; over its 56 scan captures 12 beat 4 in 46 (by 0.005-0.03 mm) and lost in 5
# (by at most 0.012 mm: the wide-open jaw, joy)
REFINE_SMOOTH = 12.0


@dataclass
class Registered:
    """points: {node: (V, 3) local points}; metrics: residuals and timings (units in keys)."""

    points: dict[str, np.ndarray]
    metrics: dict = field(default_factory=dict)


def read_export(path: str | Path) -> Scene:
    """A same-topology export as a Scene (OBJ groups / VRML DEF names = node names)."""

    return read_scene(Path(path))


def register_export(neutral: Scene, capture: Scene, path=None, reference: Scene | None = None) -> Registered:
    """Local points per node of ``neutral`` from a same-topology export.

    capture   : the export; its nodes are matched to the neutral's by DEF name (a single
                unnamed mesh is taken as the Face)
    reference : the neutral the export was made from, same topology, or None when it was
                made from ``neutral`` itself; motion = capture - reference, applied to neutral
    InputError (naming ``path``) if a node's vertex count or polygons differ.
    """
    t0 = time.perf_counter()
    mine = neutral.meshes()
    theirs = check_topology(neutral, capture, path)
    ref = _by_name(reference, mine) if reference is not None else None
    out = {}
    for name, ifs in theirs.items():
        base = mine[name]
        W = _world(capture, ifs, name)
        if ref is not None:
            _same_topology(base, ref[name], name, path)
            W = _world(neutral, base, name) + (W - _world(reference, ref[name], name))
        M = np.linalg.inv(neutral.world_matrix(name))
        out[name] = W @ M[:3, :3].T + M[:3, 3]
    moved = {n: float(np.linalg.norm(p - mine[n].points, axis=1).max()) for n, p in out.items()}
    return Registered(out, {"max_motion_mm": moved, "seconds": time.perf_counter() - t0})


def check_topology(neutral: Scene, capture: Scene, path=None) -> dict:
    """{node name: the capture's IndexedFaceSet} of the capture's meshes matched to the
    neutral's by DEF name (a single unnamed mesh is the Face); InputError naming ``path`` if
    a node's vertex count or polygons differ from the neutral's, or the Face is missing."""
    mine = neutral.meshes()
    theirs = _by_name(capture, mine)
    for name, ifs in theirs.items():
        _same_topology(mine[name], ifs, name, path)
    if "Face" in mine and "Face" not in theirs:
        raise InputError("export has no Face mesh (node names: " + ", ".join(theirs) + ")", path=path)
    return theirs


def _by_name(scene: Scene, mine: dict) -> dict:
    meshes = scene.meshes()
    if len(meshes) == 1 and not (set(meshes) & set(mine)):
        return {"Face": next(iter(meshes.values()))}
    return {n: m for n, m in meshes.items() if n in mine}


def _world(scene: Scene, ifs, name: str) -> np.ndarray:
    try:
        M = scene.world_matrix(name)
    except KeyError:
        M = np.eye(4)
    return ifs.points @ M[:3, :3].T + M[:3, 3]


def _same_topology(a, b, name: str, path) -> None:
    if a.n_points != b.n_points:
        raise InputError(f"node {name}: {b.n_points} vertices, the model's {name} has {a.n_points} "
                         "(not a same-topology export; give it as a scan instead)", path=path)
    same = np.array_equal(a.face_sizes, b.face_sizes) and np.array_equal(a.face_index, b.face_index)
    if not same and not np.array_equal(np.sort(a.triangles(), axis=1), np.sort(b.triangles(), axis=1)):
        raise InputError(f"node {name}: same vertex count but different polygons than the model "
                         "(vertex order changed?)", path=path)


@dataclass(frozen=True)
class RegistrationOptions:
    """Settings of :func:`register_scan` and its optional inputs (meanings in its docstring)."""

    landmarks: dict | None = None
    feature_points: dict | None = None
    skin: str = "Face"
    prior: np.ndarray | None = None
    mode: str = "auto"
    auto_p95_mm: float = 1.2
    vertex_colors: np.ndarray | None = None
    rest_on_capture: bool = True
    neutral_texture: object | None = None
    texture_flow: TextureFlowOptions | None = TextureFlowOptions()
    marks: MarkOptions | None = None


def register_scan(neutral: Scene, scan, *, rigid_mask: np.ndarray, scan_to_model_guess: np.ndarray,
                  options: RegistrationOptions | None = None, **changes) -> Registered:
    """Register an expression scan (a ScanCloud in mm) to the fitted neutral.

    rigid_mask          : (V_skin,) bool, skin vertices no expression moves
    scan_to_model_guess : (4, 4) starting pose (the neutral scan's, from the same session)
    landmarks           : {MPEG-4 label: (3,) mm in scan coordinates} or None
    feature_points      : label -> FeaturePoint of the neutral, to place the landmarks
    prior               : (V_skin, 3) local skin points where the motion is expected (the
                          generic table of the captured parameter played on the neutral), a
                          MotionPrior (that table and its related ones at free amplitudes,
                          fitted to the scan first: :mod:`adt_synthesis.prior_fit`), or
                          None.  Geometry alone cannot see motion along the surface (a brow
                          sliding up the forehead); the prior supplies it and the non-rigid
                          ICP corrects the rest.
    mode                : 'nricp' (non-rigid ICP from the prior or the neutral), 'normal'
                          (only a smooth motion along the normals from the prior: keeps the
                          prior's tangential motion exactly), 'normal+color' ('normal', then
                          the colour-matched slide of :mod:`adt_synthesis.color_slide` when it
                          lowers the scan-side loss), or 'auto': 'normal+color' from a fitted
                          MotionPrior, and otherwise when the normal correction leaves the
                          scan-to-fit p95 under ``auto_p95_mm`` (the prior was close; measured
                          on the synthetic subjects the normal correction is then 2-3x more
                          accurate than a free NRICP), else 'nricp' from the prior.
                          ``metrics["registration"]`` says which was used: 'normal+color'
                          only when the colour step was kept
    vertex_colors       : (V_skin, 3) the neutral's colour per skin vertex (from its scan) or
                          None; with a coloured capture scan it drives the colour step (and
                          the NRICP's last stages match colours too), which finds motion
                          along the surface where the skin's colour changes
    rest_on_capture     : finish with :mod:`adt_synthesis.capture_rest`: the part the result
                          moves furthest put on the scan as one rigid body, the face blended
                          after it, kept when it leaves the scan nearer (a jaw turning about
                          another pivot than the family's).  ``metrics["rest_on_capture"]``
                          says what it found and which was kept; with the texture-flow step
                          the capture's texture may keep the other (``by_texture``)
    neutral_texture     : the neutral scan (a coloured ScanCloud in the capture's units and
                          the session's coordinates: ``scan_to_model_guess`` is its pose) or
                          None; with a coloured capture the registration ends with the
                          texture-flow step (:mod:`adt_synthesis.texture_flow`), which slides
                          the skin along the surface where the texture shows it moved.
                          ``metrics["texture_flow"]`` says how far and whether it was kept
    texture_flow        : that step's TextureFlowOptions, or None to leave it out
    marks               : MarkOptions of the skin-marks step, or None (the default) to leave
                          it out: with the coloured neutral scan, dark marks (painted dots,
                          moles) followed from the neutral to the capture
                          (:mod:`adt_synthesis.skin_marks`; ``metrics["skin_marks"]``); a
                          subject asks for it with ``marks = true`` in ``[neutral]``
    """
    o = with_changes(RegistrationOptions, options, changes)
    landmarks, feature_points, skin, prior = o.landmarks, o.feature_points, o.skin, o.prior

    sec = {}
    t = time.perf_counter()
    cleaned = clean_scan(scan, outliers_and_normals=False)
    work = working_cloud(cleaned, WORK_VOXEL_MM)
    sec["clean_s"] = time.perf_counter() - t
    t = time.perf_counter()
    ifs, Mskin = neutral.node(skin), neutral.world_matrix(skin)
    V0, F = transform_points(Mskin, ifs.points), ifs.triangles()
    to_model, P, N, rmse = _scan_in_model_frame(V0, F, rigid_mask, work, scan_to_model_guess, neutral,
                                                feature_points)
    sec["rigid_s"] = time.perf_counter() - t
    t = time.perf_counter()
    prior_info = None
    if isinstance(prior, MotionPrior):
        prior, prior_info, to_model, P, N = fitted_prior(prior, Mskin, F, P, N, work.boundary,
                                                         _face_region(len(V0)) | rigid_mask, to_model)
    lm = _landmark_constraints(landmarks, feature_points, to_model, skin)
    init = V0 if prior is None else transform_points(Mskin, np.asarray(prior, dtype=np.float64))
    res, used, color_info = _nonrigid(o, prior_info is not None, init, V0, F, P, N, work, lm, rigid_mask)
    if color_info is not None:
        sec["color_s"] = color_info.pop("seconds")
    sec["nonrigid_s"] = time.perf_counter() - t
    rest_info, other = None, None
    if o.rest_on_capture:
        t = time.perf_counter()
        res, rest_info, other = rested(V0, F, res, P, N, work.boundary, rigid_mask, REFINE_SMOOTH)
        sec["rest_s"] = time.perf_counter() - t
    flow_info = None
    # the neutral scan registered as its own capture (the baseline) has no flow by definition
    if o.neutral_texture is not None and o.texture_flow is not None and o.neutral_texture is not scan:
        t = time.perf_counter()
        res, flow_info = textured(res, V0, F, cleaned, (o.neutral_texture, scan_to_model_guess),
                                  (to_model, P, N, work.boundary), rigid_mask, REFINE_SMOOTH, o.texture_flow, other)
        if flow_info is not None and flow_info.get("choice", {}).get("switched"):
            # the capture's texture told the candidates apart where the scan's distance did not
            rest_info.update(kept={"family": "rested", "rested": "family"}[rest_info["kept"]], by_texture=True)
        sec["texture_s"] = time.perf_counter() - t
    marks_info = None
    if o.neutral_texture is not None and o.marks is not None and o.neutral_texture is not scan:
        t = time.perf_counter()
        res, marks_info = marked(res, V0, F, cleaned, (o.neutral_texture, scan_to_model_guess),
                                 (to_model, P, N, work.boundary), rigid_mask, REFINE_SMOOTH, o.marks)
        sec["marks_s"] = time.perf_counter() - t
    pts = carried_points(neutral, skin, Mskin, V0, res.points)
    metrics = {"rigid_rmse_mm": rmse, **scan_to_fit(P, res.points, F, _face_region(len(V0))), "seconds": sec,
               "landmarks_used": sorted(landmarks) if landmarks else [],
               "registration": used, "prior": prior is not None}
    if prior_info is not None:
        metrics["prior_fit"] = prior_info
    if color_info is not None:
        metrics["color_slide"] = color_info
    if rest_info is not None:
        metrics["rest_on_capture"] = rest_info
    if flow_info is not None:
        metrics["texture_flow"] = flow_info
    if marks_info is not None:
        metrics["skin_marks"] = marks_info
    # what of the registered motion the scan shows: unseen moving skin is where the result is
    # a guess (docs/capture_registration.md measures how it predicts the error)
    metrics["coverage"] = capture_coverage(V0, res.points, F, P, N, work.boundary)
    return Registered(pts, metrics)


def _scan_in_model_frame(V0, F, rigid_mask, work, scan_to_model_guess, neutral, feature_points):
    """The working cloud in the model's frame by the rigid pose on the still regions.

    V0 : (V, 3) float64 world skin points; F : (m, 3) int64; rigid_mask : (V,) bool;
    work : the working ScanCloud; scan_to_model_guess : (4, 4) the session's pose
    returns (to_model (4, 4), P (S, 3) points, N (S, 3) normals, rmse mm of the pose)
    """

    # model -> scan on the still regions; start from the session's pose and from the
    # profile features (a capture may be taken in another head pose), keep the better
    M, rmse = still_region_pose(V0, F, rigid_mask, work, invert(scan_to_model_guess), neutral, feature_points,
                                _face_region(len(V0)))
    to_model = invert(M)
    return to_model, transform_points(to_model, work.points), transform_normals(to_model, work.normals), rmse


def _nonrigid(o: RegistrationOptions, fitted, init, V0, F, P, N, work, lm, still):
    """The skin registered non-rigidly as ``mode`` and ``auto_p95_mm`` ask (see
    :func:`register_scan`).

    fitted : whether the prior is a fitted MotionPrior; init : (V, 3) float64 world start
    (prior or neutral); V0 : (V, 3) the neutral skin; F : (m, 3) int64; P, N : (S, 3) scan
    in the model's frame; work : the working ScanCloud; lm : landmark constraints or None;
    still : (V,) bool vertices the colour step holds
    returns (NricpResult, registration used, colour step info or None)
    """
    mode, auto_p95_mm, vertex_colors = o.mode, o.auto_p95_mm, o.vertex_colors

    res, used, color_info = None, "nricp", None
    if mode in ("normal", "auto", "normal+color"):       # no prior: the still face is its own prior
        # a fitted family is kept even when the scan stays far off somewhere: on synth_0005
        # the NRICP fallback from it was worse in 3 of the 4 captures that triggered it
        # (mean error normal / NRICP: cheek lifts 1.19 / 1.63 and 1.71 / 2.16 mm, joy 1.54 /
        # 1.64) and 0.04 mm better in the fourth (joy 2.61 / 2.57)
        p95_limit = auto_p95_mm if mode == "auto" and not fitted else None
        res = normal_correction(init, F, P, N, work.boundary, REFINE_SMOOTH, p95_limit)
        if res is not None:
            used = "normal"
    if mode in ("auto", "normal+color") and res is not None:
        # the neutral scan's baseline for a capture registered this way goes through the
        # same test: the step is kept there only if the neutral scan shows a mismatch too
        res, color_info = _kept_color_step(res, F, P, N, work, vertex_colors, still)
        if color_info is not None and color_info["accepted"]:
            used = "normal+color"
    if res is None:
        res = nricp(V0, F, P, N, work.boundary, landmarks=lm, schedule=SCAN_SCHEDULE,
                    init_points=init, **_color_options(vertex_colors, work))
        # its residual is per vertex; every later step here compares the scan's own distances
        res = NricpResult(res.points, point_to_surface(P, res.points, F)[0], res.valid, res.info)
    return res, used, color_info


def _kept_color_step(res, F, P, N, work, vertex_colors, still):
    """(res, info): :func:`_color_step` from res.points (V, 3); res is replaced (residual
    against P (S, 3)) only when the step is accepted; info None without colours."""
    Y, info = _color_step(res.points, F, P, N, work, vertex_colors, still)
    if info is not None and info["accepted"]:
        res = NricpResult(Y, point_to_surface(P, Y, F)[0], np.ones(len(Y), bool))
    return res, info


def _color_step(Y, F, P, N, work, vertex_colors, still):
    """adt_synthesis.color_slide on a coloured capture from Y (n, 3), still (n,) bool the
    vertices held: (points (n, 3), info), info None without colours on both sides."""
    filled = _filled_colors(vertex_colors, work)
    if filled is None:
        return Y, None

    t = time.perf_counter()
    C, known = filled
    region = _face_region(len(Y)) & known
    Y2, info = color_slides(Y, F, P, N, work.boundary, C, work.colors, region, still=still,
                            refine_smooth=REFINE_SMOOTH)
    info["seconds"] = time.perf_counter() - t
    return Y2, info


def _filled_colors(vertex_colors, work):
    """(C (n, 3), known (n,) bool): the neutral's vertex colours with the unknown ones set to
    the median, or None when either side has no colours or most vertices have none."""
    if vertex_colors is None or work.colors is None:
        return None
    C = np.asarray(vertex_colors, dtype=np.float64)
    known = np.all(np.isfinite(C), axis=1)
    if known.mean() < 0.5:
        return None
    return np.where(known[:, None], C, np.nanmedian(C[known], axis=0)), known


def _face_region(n: int) -> np.ndarray:
    """(n,) bool: the generic head's face region when it fits the skin, else every vertex."""
    try:
        from headmodel.generic import generic_regions

        face = np.asarray(generic_regions()["face"], bool)
    except (ImportError, KeyError, OSError, ValueError):
        return np.ones(n, bool)
    return face if len(face) == n else np.ones(n, bool)


def _color_options(vertex_colors, work) -> dict:
    """NRICP colour matching between the neutral's vertex colours and the capture scan's."""
    filled = _filled_colors(vertex_colors, work)
    if filled is None:
        return {}

    return {"colors": (normalise_colors(filled[0]), normalise_colors(work.colors)),
            "color_weight": COLOR_WEIGHT_MM, "color_stages": 2}


def _landmark_constraints(landmarks, feature_points, to_model, skin):
    if not landmarks or not feature_points:
        return None

    ids, pos = [], []
    for label, p in landmarks.items():
        fp = feature_points.get(label)
        if fp is None or fp.node != skin or fp.vertex is None:
            continue
        ids.append(fp.vertex)
        pos.append(transform_points(to_model, np.asarray(p, dtype=np.float64)[None])[0])
    if not ids:
        return None
    return np.array(ids, dtype=np.int64), np.array(pos)
