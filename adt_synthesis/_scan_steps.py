"""Steps of :func:`adt_synthesis.registration.register_scan` that need nothing of that
module: the motion prior fitted to the scan, the normal correction, the result rested on
the capture (:mod:`adt_synthesis.capture_rest`), and the registered skin carried into the
neutral's scene.  Plain functions on arrays, in the model's frame."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from adt_synthesis.prior_fit import fit_prior, fit_prior_pose
from adt_synthesis.prior_widen import fit_wide
from adt_synthesis.skin_marks import attach_marks, find_marks, mark_slide
from adt_synthesis.texture_flow import attach_texture, luminance, texture_slide
from fitting.nonrigid.nricp import NricpResult, normal_refine
from fitting.rigid import invert, transform_normals, transform_points
from fitting.scan.cleaning import clean_scan, working_cloud
from headmodel.geometry import vertex_normals
from headmodel.surface_distance import distance_stats, on_boundary, point_to_surface
from adt_synthesis.capture_rest import fitted_blend, rigid_part_on_scan
from fitting import carry_along

__all__ = ["fitted_prior", "normal_correction", "rested", "textured", "marked", "carried_points",
           "capture_coverage", "scan_to_fit", "REST_MIN_GAIN"]

# the rigid-part result replaces the family's only when it lowers the clipped scan loss by
# this fraction (prior_fit.MIN_GAIN's rule, measured again here, docs/capture_registration.md):
# every capture that gained more improved (hinge jaws 11 of 11 at 12-48 %; synth_0005's cheek
# lifts 4 of 4 at 16-21 %), while of synth_0005's 10 below it (0.1-5 %) 7 got worse (eyelids
# 0.23 -> 0.40 mm: a lid sliding over the eyeball is no rigid part)
REST_MIN_GAIN = 0.10
# the gate's scan loss is clipped here (mm): farther scan has no counterpart on the skin
REST_CLIP_MM = 3.0
# scan farther than this (mm) from the registered skin is not the skin's (a torso under the
# chin finds the chin's underside): the scan fit's metrics draw the same line
# (fitting.scan.metrics); a rigid misalignment still reads half of it, over
# personalize.MAX_SCAN_TO_FIT_MM
COVER_MM = 5.0
# the working cloud's voxel (mm), as register_scan makes it
WORK_VOXEL_MM = 1.5


def fitted_prior(prior, Mskin, F, P, N, border, pose_region, to_model):
    """The MotionPrior ``prior`` fitted to the scan, then the rigid pose refined with it.

    Mskin       : (4, 4) float64 skin -> world
    F           : (m, 3) int64 skin triangles
    P, N        : (S, 3) float64 scan points and unit normals in the model's frame
    border      : (S,) bool scan border flags, or None
    pose_region : (V,) bool skin vertices the pose is fitted on
    to_model    : (4, 4) float64 scan -> model
    returns (points (V, 3) local skin points at the fitted amplitudes, info, to_model, P, N),
    the last three moved by the refined pose when it is accepted
    """

    # the generic motion family fitted to this scan first: its amplitudes absorb what
    # the person does differently along the surface (a jaw glide), which neither the
    # normal correction nor a free NRICP can see
    x, info = fit_prior(prior, Mskin, F, P, N, border)
    wide = fit_wide(prior, Mskin, F, P, N, border)
    if wide is not None and wide[1]["accepted"]:
        # the person's motion spreads wider than the generic table's patch (a cheek
        # lift carrying the whole cheek): the family with the wider copy instead
        prior, (x, info) = prior.wide, wide
    elif wide is not None:
        info["wide"] = {k: wide[1][k] for k in ("score", "wide_share", "accepted")}
    # then the pose with it, over the whole face: motion that reaches the still regions
    # (a cheek lift moves the nose bridge) is the family's, not a rigid shift
    x, T, info["pose"] = fit_prior_pose(prior, Mskin, F, P, N, border, x, pose_region,
                                        amplitudes=info["accepted"])
    if info["pose"]["accepted"]:
        # the model moved by T is the scan moved by T^-1, which keeps the model's frame
        to_model = invert(T) @ to_model
        P = transform_points(invert(T), P)
        N = transform_normals(invert(T), N)
    info["x"] = np.asarray(x, float).tolist()
    return prior.points(x), info, to_model, P, N


def normal_correction(init, F, P, N, border, smooth, p95_limit):
    """The skin moved from ``init`` by a smooth motion along its normals onto the scan.

    init      : (V, 3) float64 world skin points (the prior, or the still neutral)
    F         : (m, 3) int64 skin triangles
    P, N      : (S, 3) float64 scan points and unit normals in the model's frame
    border    : (S,) bool scan border flags, or None
    smooth    : edge weight of the correction's smoothing
    p95_limit : mm, or None to keep the correction however far the scan stays
    returns NricpResult (points (V, 3), residual (S,) scan-to-fit mm), or None when the
    p95 distance of the scan off the skin's rim (beyond the neck's cut, the eye and mouth
    openings) to the corrected skin is not within ``p95_limit``
    """

    Y = normal_refine(init, F, P, N, border, smooth=smooth)
    d, _, tri, bary = point_to_surface(P, Y, F)
    # a neck below the model's cut or shoulders are far from any skin however well it fits;
    # no distance cut-off as in scan_to_fit: the gate is there to see a correction that misses
    covered = ~on_boundary(F, tri, bary)
    if p95_limit is not None and not (covered.any() and np.percentile(d[covered], 95) <= p95_limit):
        return None
    return NricpResult(Y, d, np.ones(len(Y), bool))


def rested(V0, F, res, P, N, border, still, smooth):
    """(NricpResult, info, other NricpResult or None): the registration res (points (V, 3),
    residual (S,) per scan point) kept, or replaced by one resting on the capture when that
    leaves the scan P, N (S, 3) nearer by REST_MIN_GAIN (``other``: the candidate not kept,
    for the texture to judge again, :func:`textured`): the
    part res moves furthest from the neutral V0 (V, 3) put on the scan rigidly
    (:func:`adt_synthesis.capture_rest.rigid_part_on_scan`), the face following it
    by a blend weight fitted to the scan (:func:`adt_synthesis.capture_rest.fitted_blend`),
    ``still`` (V,) bool where res has them, then corrected along the normals (``smooth``)
    like res itself."""

    def loss(d, within=None):
        # clipped: scan the skin has no counterpart for (hair, shoulders) weighs the same
        ok = np.isfinite(d) if within is None else within
        return float(np.mean(np.minimum(d[ok], REST_CLIP_MM)))

    info = {"loss_family_mm": loss(res.residual), "kept": "family"}
    part = rigid_part_on_scan(V0, res.points, P, N)
    if part is None:
        return res, info, None
    Y, fit = fitted_blend(V0, F, res.points, part, P, N, border=border)
    Y[still] = res.points[still]
    rest = normal_correction(Y, F, P, N, border, smooth, None)
    # the gain is judged on the scan either result reaches: points both leave beyond the clip
    # (a neck below the model's cut, hair, shoulders) add the same to both losses and only
    # shrink the relative gain, by the share of such scan (an ICT-FaceKit head's neck: ~35 %
    # of the scan, which took the gains of 10-50 % down to 0-10 %)
    near = np.isfinite(res.residual) & np.isfinite(rest.residual) & (
        np.minimum(res.residual, rest.residual) < REST_CLIP_MM)
    info["loss_family_mm"] = loss(res.residual, near)
    info.update(rigid_part_rmse_mm=part[2], rigid_part_vertices=len(part[0]), loss_rested_mm=loss(rest.residual, near),
                gate_scan_share=float(near.mean()),
                blend_seen=fit["seen"], blend_rms_mm=fit["rms_mm"], blend_vertices=fit["free"], blend=fit["blend"])
    if info["loss_rested_mm"] < (1.0 - REST_MIN_GAIN) * info["loss_family_mm"]:
        info["kept"] = "rested"
        return rest, info, res
    return res, info, rest


def textured(res, V0, F, capture, neutral_texture, frame, still, smooth, options, other=None):
    """(NricpResult, info or None): res (points (V, 3), residual (S,)) slid along the surface
    where the capture's texture says the skin went (:mod:`adt_synthesis.texture_flow`), then
    put back onto the scan by the normal correction.  other: a second candidate (NricpResult,
    :func:`rested`'s) the texture may prefer (``info["choice"]``), or None.

    V0 (V, 3) the neutral skin; F (m, 3); capture: the cleaned capture ScanCloud (scan
    coordinates); neutral_texture: (neutral scan ScanCloud, (4, 4) its scan -> model pose);
    frame: (to_model (4, 4), P (S, 3), N (S, 3), border (S,) or None), the working cloud in
    the model's frame; still (V,) bool held; smooth: the normal correction's; options:
    TextureFlowOptions.  None (res unchanged) when either scan has no colours.
    """

    neutral, scan_to_model = neutral_texture
    if capture.colors is None or neutral.colors is None:
        return res, None
    to_model, P, N, border = frame
    tex = attach_texture(V0, F, transform_points(scan_to_model, neutral.points), neutral.colors,
                         max_mm=options.attach_mm)
    region = np.zeros(len(V0), bool)
    region[np.unique(F)] = True
    region &= ~still
    Y, info = texture_slide(res.points, F, tex, transform_points(to_model, capture.points),
                            luminance(capture.colors), region, still,
                            lambda X: normal_refine(X, F, P, N, border, smooth=smooth), options,
                            other=None if other is None else other.points)
    if info.get("choice", {}).get("switched"):
        res = other
    if info["rounds_kept"]:
        res = NricpResult(Y, point_to_surface(P, Y, F)[0], np.ones(len(Y), bool))
    return res, info


def marked(res, V0, F, capture, neutral_texture, frame, still, smooth, options):
    """(NricpResult, info or None): res slid along the surface so the dark marks of the
    neutral scan (painted dots, moles) land on the capture's (:mod:`adt_synthesis.skin_marks`),
    then put back onto the scan by the normal correction.  Arguments as :func:`textured`'s,
    options: MarkOptions.  None (res unchanged) when either scan has no colours."""
    neutral, scan_to_model = neutral_texture
    if capture.colors is None or neutral.colors is None:
        return res, None
    to_model, P, N, border = frame
    attached = attach_marks(V0, F, transform_points(scan_to_model, _neutral_marks(neutral, options)),
                            max_mm=options.attach_mm)
    marks = find_marks(transform_points(to_model, capture.points), capture.colors,
                       None if border is None else P[border], options=options)
    Y, info = mark_slide(res.points, F, attached, marks, still,
                         lambda X: normal_refine(X, F, P, N, border, smooth=smooth), options)
    if info["rounds_kept"]:
        res = NricpResult(Y, point_to_surface(P, Y, F)[0], np.ones(len(Y), bool))
    return res, info


# the neutral scan's marks (its own frame) for the last neutral scan and options asked: every
# capture of a subject is registered against the same neutral, whose marks are found once
_LAST_NEUTRAL_MARKS: list = [None, None, None]


def _neutral_marks(neutral, options):
    """(K, 3) the marks of the neutral ScanCloud ``neutral``, its working cloud's border
    keeping cut marks out; found once per neutral scan object and options."""
    if _LAST_NEUTRAL_MARKS[0] is not neutral or _LAST_NEUTRAL_MARKS[1] != options:
        seen = working_cloud(clean_scan(neutral, outliers_and_normals=False), WORK_VOXEL_MM)
        _LAST_NEUTRAL_MARKS[:] = [neutral, options,
                                  find_marks(neutral.points, neutral.colors, seen.points[seen.boundary], options=options)]
    return _LAST_NEUTRAL_MARKS[2]


def scan_to_fit(P, Y, F, face=None) -> dict:
    """How far the scan P (S, 3) lies from the registered skin Y (V, 3), F (m, 3): distance
    statistics (mm) over the scan the skin covers ("scan_to_fit_mm"), over every scan point
    ("scan_to_fit_all_points_mm"), over the covered scan nearest the face region ``face``
    (V,) bool ("scan_to_face_mm", when given), and the covered share.  A scan point is
    covered when its closest skin point is not on the skin's rim and within COVER_MM: a real
    head's neck below the model's cut, its shoulders and hair (an ICT-FaceKit head's neck:
    ~35 % of its scan) say how far the model reaches, not whether it lies on the capture.
    The face is what a capture registers; the rest (skull, ears) keeps the neutral fit's."""
    d, _, tri, bary = point_to_surface(P, Y, F)
    covered = ~on_boundary(F, tri, bary) & (d < COVER_MM)
    out = {"scan_to_fit_mm": distance_stats(d[covered]), "scan_to_fit_all_points_mm": distance_stats(d),
           "scan_covered_share": float(covered.mean()) if len(d) else 0.0}
    if face is not None:
        out["scan_to_face_mm"] = distance_stats(d[covered & np.all(np.asarray(face, bool)[F[tri]], axis=1)])
    return out


def capture_coverage(V0, Y, F, P, N, border=None, *, moving_mm: float = 0.5, seen_mm: float = 2.0) -> dict:
    """How much of what the registration Y (V, 3) moves from the neutral V0 (V, 3) (mesh F
    (m, 3)) the scan P, N (S, 3) shows (``border`` (S,) bool its edge points): the moving
    vertices (over ``moving_mm``), the share of them with no scan point within ``seen_mm``
    facing their way (the inside of the mouth, holes: there the registration is the
    smoothness's guess, not the capture's), the mean motion of those unseen ones, the mean
    point-to-plane distance of the seen ones, and the moved share of the whole face motion
    the scan does not see (unseen vertices' motion over all moving vertices' motion)."""
    m = np.linalg.norm(Y - V0, axis=1)
    ids = np.flatnonzero(m > moving_mm)
    out = {"moving_vertices": int(len(ids)), "unseen_share": None, "unseen_motion_mm": None,
           "seen_plane_mm": None, "unseen_motion_share": None}
    if len(ids) == 0:
        return out
    dist, j = cKDTree(P).query(Y[ids])
    ok = np.ones(len(P), bool) if border is None else ~np.asarray(border, bool)
    seen = (dist < seen_mm) & ok[j] & (np.sum(vertex_normals(Y, F)[ids] * N[j], axis=1) > 0.5)
    out.update(unseen_share=float(1.0 - seen.mean()), unseen_motion_share=float(m[ids][~seen].sum() / m[ids].sum()),
               unseen_motion_mm=float(m[ids][~seen].mean()) if (~seen).any() else 0.0,
               seen_plane_mm=float(np.abs(np.sum(N[j] * (Y[ids] - P[j]), axis=1))[seen].mean()) if seen.any() else None)
    return out


def carried_points(neutral, skin, Mskin, V0, Y) -> dict:
    """{node: (n, 3) local points}: the neutral with its skin at Y (V, 3) float64 world and
    every other mesh carried along (fitting.carry_along) from the skin's V0 (V, 3) world;
    Mskin (4, 4) skin -> world."""

    after = neutral.copy()
    Mi = np.linalg.inv(Mskin)
    after.node(skin).points = Y @ Mi[:3, :3].T + Mi[:3, 3]
    carry_along.carry_scene(after, skin, V0, Y)
    return {n: m.points for n, m in after.meshes().items()}
