"""The neutral fit: the generic head, feature-aligned, scaled, then fitted to a range scan.

``fit_neutral_to_scan`` composes the stages, each in its own module:
clean (cleaning) -> profile features (profile, profile_reference, features) -> similarity +
piecewise vertical and horizontal scaling (initial_scaling) -> coverage check -> non-rigid ICP
on the skin (fitting.nonrigid; its last stages also match the skin texture's colours to a
coloured scan's, color_match)
-> eyes, teeth, tongue, hair and Transform centres carried along (carry_along) -> metrics.

The model frame is the generic head's: after the fit, the fitted Face is read as a scaled
copy of the generic Face (similarity Procrustes over the shared vertex order, on the
vertices the scan saw) and placed where the generic, scaled about its eyes' midpoint, would
be; that rigid motion is folded into ``scan_to_model``.  (Any such rule is a convention: a
synthetic truth whose face was moved relative to the generic's skull by identity targets
differs from it by that motion, which no scan can reveal.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fitting.neutral_fit import FitResult, fapu_metrics, move_all_but, working_skin
from fitting.scan.confidence import LIMITS
from fitting.scan.mouth import mouth_slit
from fitting.scan.profile import MPEG4_LABELS
from fitting.scan.profile_points import generic_profile_positions, surface_samples, with_lateral
from headmodel.errors import InputError
from headmodel.options import with_changes
from fitting import carry_along
from fitting.nonrigid.nricp import nricp
from fitting.rigid import decompose_similarity, icp, invert, similarity_matrix, transform_points, umeyama
from fitting.scan import initial_scaling as isc
from fitting.scan.cleaning import clean_scan, face_coverage, working_cloud
from fitting.scan.color_match import normalise_colors, skin_like, template_vertex_colors
from fitting.scan.confidence import FitRefused, fit_confidence
from fitting.scan.densify import densify_mesh
from fitting.scan.features import profile_features
from fitting.scan.frame import upright_scan
from fitting.scan.metrics import fit_metrics
from fitting.scan.profile_reference import reference_profile
from headmodel.feature_points import feature_point_positions

__all__ = ["ScanFitOptions", "ScanFitResult", "FitResult", "fit_neutral_to_scan", "MIN_FACE_COVERAGE", "COLOR_WEIGHT_MM", "COLOR_STAGES"]

# too little face to fit is refused before the non-rigid stage, at the confidence check's limit
MIN_FACE_COVERAGE = LIMITS["face_coverage_share"]
# colour matching (fitting.scan.color_match): mm per colour unit, last stages of the schedule
COLOR_WEIGHT_MM, COLOR_STAGES = 80.0, 4
# scan-to-template claims (fitting.nonrigid.reverse): weight on the face (last stages only: in
# the stiff ones they drag the ears' feature points ~0.7 mm), on the eyelids (whose folds
# they pull along the surface, every stage); heights smoothed less than nricp's default,
# so a sharp chin is reached between the coarse skin's vertices
REVERSE_WEIGHT, EYELID_REVERSE_WEIGHT, REVERSE_STAGES, REFINE_SMOOTH = 1.0, 10.0, 2, 0.3
# profile features strong enough to hold the fit to the end (others only place the scaling)
_CONSTRAINED = ("nose_tip", "mouth", "upper_lip", "lower_lip", "chin_boss", "nose_bridge")
# copies of one vertex (the closed lips' upper and lower contact) lie this close (mm)
_COINCIDENT_MM = 0.05


@dataclass(frozen=True)
class _LandmarkPairs:
    """The similarity's correspondences (from _landmark_pairs): label -> generic position,
    label -> scan position, label -> weight."""

    generic: dict
    scan: dict
    weights: dict


def _landmark_pairs(gen_prof, scan_prof, scene, fps, landmarks_mm):
    """(generic positions, scan positions, weights, report) for the similarity."""

    report = {}
    if landmarks_mm and fps:
        gpos = feature_point_positions(scene, {k: v for k, v in fps.items() if k in landmarks_mm})
        if len(gpos) >= 4:
            for k in gpos:
                report[k] = {"source": "landmarks.json", "confidence": 1.0}
            return gpos, {k: landmarks_mm[k] for k in gpos}, {k: 1.0 for k in gpos}, report
    g = {k: p for k, (p, c) in gen_prof.features.items()}
    s = {k: p for k, (p, c) in scan_prof.features.items() if c >= 0.3}
    w = {k: c for k, (p, c) in scan_prof.features.items()}
    # the frame search has already put the face upright and forward, so a flat nose (a weak
    # tip, confidence under 0.3) still anchors the similarity, at its own weight; whether
    # the fit then settled is the confidence check's to say (fitting.scan.confidence)
    if w.get("nose_tip", 0.0) > 0.0:
        s["nose_tip"] = scan_prof.features["nose_tip"][0]
    if "nose_tip" not in s:
        raise InputError("no nose tip found on the scan's profile: is it a face scan?")
    for k in s:
        report[MPEG4_LABELS.get(k, k)] = {"feature": k, "source": "profile",
                                          "confidence": round(float(w[k]), 3)}
    g, s = with_lateral(g, gen_prof), with_lateral(s, scan_prof)
    w.update({"_left": 1.0, "_right": 1.0})
    return g, s, w, report


@dataclass
class ScanFitResult(FitResult):
    """FitResult plus upright: the fitting.scan.frame.UprightScan (frame, unit, head cut found)."""

    upright: object = None


@dataclass(frozen=True)
class ScanFitOptions:
    """Settings of :func:`fit_neutral_to_scan` (meanings in its docstring); nricp_options: NricpOptions field changes."""

    skin: str = "Face"
    face_mask: np.ndarray | None = None
    voxel_mm: float = 1.5
    max_nodes: int = 2500
    nricp_options: dict | None = None
    seed_scaling: bool = True
    eyelid_mask: np.ndarray | None = None


def fit_neutral_to_scan(scene_generic, feature_points: dict, scan, landmarks: dict | None = None,
                        options: ScanFitOptions | None = None, **changes) -> ScanFitResult:
    """Fit the generic head to a scan.

    scene_generic : the generic Scene (not modified); feature_points : label -> FeaturePoint
    scan : a ScanCloud from ``load_scan`` (a declared unit or "auto", any frame: fitting.scan.frame
    finds the head, its unit and frame); landmarks : MPEG-4 label -> (3,) in the scan's
    declared unit (landmarks.json) or None; face_mask : (V_skin,) bool, the face region
    (coverage check and face metrics), default every skin vertex in front of the ears;
    nricp_options : extra keyword arguments for :func:`fitting.nonrigid.nricp.nricp` (schedule, ...);
    seed_scaling : False skips the piecewise vertical / horizontal scaling (for comparison);
    eyelid_mask : (V_skin,) bool, default the generic head's 'eyelids' region when it fits.
    """

    o = with_changes(ScanFitOptions, options, changes)
    t = time.perf_counter()
    # any scanner's frame and unit: upright, +z-facing, mm, the head cut from a bust
    up = upright_scan(scan, scene_generic, feature_points, landmarks, skin=o.skin)
    try:
        return _fit_upright(scene_generic, feature_points, scan, up, time.perf_counter() - t, o)
    except FitRefused:
        raise
    except InputError as e:  # no face profile, too little of the face: refused with the frame seen
        raise FitRefused(str(e), upright=up) from None


def _fit_upright(scene_generic, feature_points, scan, up, orient_s, o: ScanFitOptions) -> ScanFitResult:
    """fit_neutral_to_scan's stages after the frame search (up: fitting.scan.frame.UprightScan;
    o: its options)."""
    skin, face_mask, voxel_mm, max_nodes = o.skin, o.face_mask, o.voxel_mm, o.max_nodes
    nricp_options, seed_scaling, eyelid_mask = o.nricp_options, o.seed_scaling, o.eyelid_mask

    sec = {"orient_s": orient_s}
    pre = up.pre @ similarity_matrix(scan.unit_mm, np.eye(3), np.zeros(3))  # file -> upright mm
    scan = up.scan
    t = time.perf_counter()
    full = densify_mesh(clean_scan(scan, outliers_and_normals=False), voxel_mm)
    work = working_cloud(full, voxel_mm)
    sec["clean_s"] = time.perf_counter() - t

    t = time.perf_counter()
    scene, ifs, Mskin, V0, F = working_skin(scene_generic, skin)
    Pg, Ng = surface_samples(V0, F)
    ref = reference_profile(Pg, Ng, generic_profile_positions(scene, feature_points))
    gen_prof = ref.profile
    try:
        scan_prof = profile_features(work.points, work.normals, ref)
    except ValueError as e:
        raise InputError(f"cannot find a face profile on the scan ({e}): is it a head scan?") from None
    slit = _with_slit(scan_prof, full)
    lm_mm = up.landmarks_mm
    g, s, w, report = _landmark_pairs(gen_prof, scan_prof, scene_generic, feature_points, lm_mm)
    if slit and report.get(MPEG4_LABELS["mouth"], {}).get("source") == "profile":
        report[MPEG4_LABELS["mouth"]]["source"] = "profile slit"
    sec["profile_s"] = time.perf_counter() - t

    t = time.perf_counter()
    ini = _initialise(work, full, gen_prof, scan_prof, _LandmarkPairs(g, s, w), V0, Pg, Ng,
                      face_mask=face_mask, seed_scaling=seed_scaling)
    to_model, Pm, Nm, Vi, scale = ini["to_model"], ini["Pm"], ini["Nm"], ini["Vi"], ini["scale"]
    face_mask = ini["face_mask"]
    sec["initial_scaling_s"] = time.perf_counter() - t

    cover = face_coverage(type(work)(Pm, Nm, None, None, work.boundary), Vi[face_mask], max_dist_mm=6.0)
    if cover < MIN_FACE_COVERAGE:
        raise InputError(f"the scan covers only {cover:.0%} of the face (need "
                         f"{MIN_FACE_COVERAGE:.0%}): too partial, or not a face scan")

    t = time.perf_counter()
    landmarks_arg, lw = _constraints(report, feature_points, skin, F, V0, ini["pg"], ini["ps"], lm_mm,
                                     to_model, {k: c for k, (p, c) in scan_prof.features.items()})
    opts = {**_color_options(scene, skin, work, face_mask),
            **_reverse_options(work, face_mask, eyelid_mask, voxel_mm), **(nricp_options or {})}
    res = nricp(V0 * scale, F, Pm, Nm, work.boundary, landmarks=landmarks_arg, landmark_weight=lw,
                init_points=Vi, max_nodes=max_nodes, **opts)
    sec["nricp_s"] = time.perf_counter() - t

    t = time.perf_counter()
    # everything else starts from the similarity-scaled generic and follows the skin's whole
    # motion from there (seed scaling + NRICP), eyeballs rigidly
    S = similarity_matrix(scale, np.eye(3), np.zeros(3))
    ifs.points = transform_points(invert(Mskin), res.points)
    move_all_but(scene, skin, S)
    how = carry_along.carry_scene(scene, skin, transform_points(S, V0), res.points)
    A = _model_frame(scene, scene_generic, how, res.points, V0, res.valid)
    move_all_but(scene, None, A)
    Vfit = transform_points(A, res.points)
    scan_to_model = A @ to_model @ pre
    sec["carry_along_s"] = time.perf_counter() - t

    t = time.perf_counter()
    metrics, colors = fit_metrics((full, work), ini, res, A, (Vfit, F), cover, report, landmarks_arg,
                                  how, scan_to_model)
    metrics.update(fapu_metrics(scene, feature_points))
    metrics["scan_frame"] = {**up.orientation.report(), "head_cut_kept_share": round(up.head_kept, 3)}
    sec["metrics_s"] = time.perf_counter() - t
    metrics["stage_seconds"] = {k: round(v, 3) for k, v in sec.items()}
    metrics["total_seconds"] = round(sum(sec.values()), 3)
    metrics["confidence"] = fit_confidence(metrics)
    return ScanFitResult(scene, scan_to_model, metrics, res.residual, colors, upright=up)


def _initialise(work, full, gen_prof, scan_prof, pairs: _LandmarkPairs, V0, Pg, Ng, *, face_mask, seed_scaling):
    """The seed's stage: similarity on the landmark pairs, piecewise vertical and per-band
    horizontal scaling of the generic, then a robust rigid ICP of the scan onto it.
    Returns a dict: to_model (4, 4) scan mm -> model, Pm, Nm (M, 3) the working scan in model
    coordinates, Pfull (N, 3), Vi (V, 3) the initialised skin, scale, knots, wrap factors,
    T_icp (4, 4), pg / ps profile features (generic / scan frame), face_mask (V,)."""

    scale, R, tr = decompose_similarity(isc.landmark_similarity(pairs.generic, pairs.scan, pairs.weights))
    to_model = invert(similarity_matrix(1.0, R, tr))   # scan mm -> model (generic frame * scale)
    Pm = transform_points(to_model, work.points)
    pg = {k: p for k, (p, c) in gen_prof.features.items()}
    ps = {k: p for k, (p, c) in scan_prof.features.items() if c >= 0.3}
    gen_m = {k: scale * p for k, p in pg.items()}
    scan_m = {k: transform_points(to_model, p[None])[0] for k, p in ps.items()}
    conf = {k: c for k, (p, c) in scan_prof.features.items()}
    kf, kt = isc.vertical_knots({k: p[1] for k, p in gen_m.items()}, {k: p[1] for k, p in scan_m.items()},
                                weights=conf)
    if face_mask is None:
        face_mask = V0[:, 2] > pg["nose_tip"][2] - 75.0
    face_mask = np.asarray(face_mask, bool)
    z_cut = gen_m["nose_tip"][2] - 60.0 * scale
    y_range = (V0[face_mask, 1].min() * scale, V0[face_mask, 1].max() * scale)
    cen, fac = isc.wrap_factors(isc.scale_vertically(Pg * scale, kf, kt), Pm, z_cut=z_cut,
                                y_range=y_range)
    if not seed_scaling:
        kf, kt, fac = kf[:0], kt[:0], np.ones_like(fac)

    def init_map(P):
        return isc.scale_horizontally(isc.scale_vertically(P * scale, kf, kt), cen, fac)

    # landmarks fix the pose only as well as they are found: a robust rigid ICP of the scan
    # onto the scaled generic face takes out the rest before the non-rigid fit
    Pi = init_map(Pg)
    front = Pi[:, 2] > z_cut
    sub = np.random.default_rng(0).choice(len(Pm), min(len(Pm), 12000), replace=False)
    T, _ = icp(Pm[sub], Pi[front], Ng[front], max_dist=8.0, iterations=20)  # scalings < 25 %:
    T, _ = icp(Pm[sub], Pi[front], Ng[front], init=T, max_dist=4.0, iterations=20)  # normals ok
    to_model = T @ to_model
    return {"to_model": to_model, "Pm": transform_points(T, Pm), "Nm": work.normals @ R @ T[:3, :3].T,
            "Pfull": transform_points(to_model, full.points), "Vi": init_map(V0), "scale": scale,
            "knots": (kf, kt), "wrap": fac, "T_icp": T, "pg": pg, "ps": ps, "face_mask": face_mask}


def _with_slit(profile, full) -> bool:
    """Whether the profile's mouth was replaced by the slit between the lips on the dense
    scan ``full`` (:mod:`fitting.scan.mouth`), which it is when that is the surer of the
    two."""
    if full.normals is None:
        return False
    slit = mouth_slit(full.points, full.normals, profile)
    if slit is None or slit[1] <= profile.features.get("mouth", (None, 0.0))[1]:
        return False
    profile.features["mouth"] = slit
    return True


def _color_options(scene, skin, work, face_mask) -> dict:
    """NRICP colour-matching options when both the scan and the skin's texture have colour."""

    Ct = template_vertex_colors(scene, skin) if work.colors is not None else None
    if Ct is None or len(Ct) != len(face_mask):
        return {}
    return {"colors": (normalise_colors(Ct, face_mask), normalise_colors(work.colors)),
            "color_weight": COLOR_WEIGHT_MM, "color_stages": COLOR_STAGES}


def _reverse_options(work, face_mask, eyelids, voxel_mm) -> dict:
    """NRICP options for border matches within a voxel of the rim, scan-to-template claims
    on the face and, when the scan's colours tell skin from the eyeball seen through the
    eye opening, point-to-point claims on the eyelids (fitting.nonrigid.reverse)."""

    opts = {"border_slack": voxel_mm, "refine_smooth": REFINE_SMOOTH, "reverse_mask": face_mask,
            "reverse_weight": REVERSE_WEIGHT, "reverse_stages": REVERSE_STAGES}
    if eyelids is None:
        try:
            from headmodel.generic import generic_regions

            eyelids = generic_regions()["eyelids"]
        except (ImportError, KeyError, OSError, ValueError):
            eyelids = None
    if work.colors is None or eyelids is None or len(eyelids) != len(face_mask):
        return opts
    eyelids = np.asarray(eyelids, bool)
    opts.update(reverse_mask=face_mask | eyelids, reverse_slide=eyelids,
                reverse_points=skin_like(work.colors),
                reverse_weight=np.where(eyelids, EYELID_REVERSE_WEIGHT, REVERSE_WEIGHT),
                slide_stages=99)
    return opts


def _constraints(report, fps, skin, F, V0, pg, ps, lm_mm, to_model, conf):
    """NRICP landmark terms ((ids (L, 3), bary (L, 3), targets (L, 3)) or None, weight):
    the subject's landmarks.json points on the skin when it gave them (strong), otherwise
    the sharpest automatic profile features (weak: found to ~1-2 mm)."""

    ids, bary, pos = [], [], []
    user = [k for k, v in report.items() if v.get("source") == "landmarks.json"]
    if user:
        for k in user:
            fp = fps[k]
            if fp.node != skin:
                continue
            if fp.vertex is not None:
                ids.append([fp.vertex] * 3)
                bary.append([1.0, 0.0, 0.0])
            else:
                ids.append(F[fp.triangle])
                bary.append(fp.bary)
            pos.append(transform_points(to_model, lm_mm[k][None])[0])
        weight = 10.0
    else:
        for k in _CONSTRAINED:
            if k in pg and k in ps and conf.get(k, 0.0) >= 0.5:
                d = np.linalg.norm(V0 - pg[k], axis=1)
                held = [int(np.argmin(d))]
                if report.get(MPEG4_LABELS.get(k, k), {}).get("source") == "profile slit":
                    # where the lips meet: the closed lips' contact has an upper and a lower
                    # copy, and holding only one let the other lip fold over it (ICT-FaceKit
                    # identities 12 and 13 by 6.0 and 6.5 mm).  A mouth carried over from the
                    # generic's profile holds only one: holding both there cost the synthetic
                    # heads 0.03-0.23 mm of lips p95 (docs/capture_registration.md)
                    held = np.flatnonzero(d <= d.min() + _COINCIDENT_MM)
                for v in held:
                    ids.append([int(v)] * 3)
                    bary.append([1.0, 0.0, 0.0])
                    pos.append(transform_points(to_model, ps[k][None])[0])
        weight = 3.0
    if not ids:
        return None, weight
    return (np.array(ids, np.int64), np.array(bary, float), np.array(pos)), weight


def _model_frame(scene, generic, how: dict, V_fit: np.ndarray, V_generic: np.ndarray,
                 seen: np.ndarray) -> np.ndarray:
    """(4, 4) rigid motion to model coordinates.

    The fitted Face is read as a scaled copy of the generic Face: a similarity Procrustes
    over their shared vertex order (the vertices the scan saw (n,) bool, the rest being
    extrapolation) gives scale s, rotation R and translation t; the model is then placed
    where the generic, scaled by s about its eyes' midpoint, would be.  So a person's model
    sits where the generic head sits, and a bigger head grows about the eyes.
    """

    w = seen.astype(float) if seen.sum() >= 10 else np.ones(len(V_fit))
    s, R, t = decompose_similarity(umeyama(V_generic, V_fit, w + 1e-9, with_scale=True))
    eyes = [k for k, v in how.items() if v == "rigid"]
    if eyes:
        origin = np.mean([generic.world_points(e).mean(axis=0) for e in eyes], axis=0)
    else:
        origin = np.average(V_generic, axis=0, weights=w + 1e-9)
    A = np.eye(4)
    A[:3, :3] = R.T
    A[:3, 3] = -R.T @ t + (1.0 - s) * origin
    return A


