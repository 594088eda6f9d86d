"""The neutral fit from a front and a side photo of a head with the generic head's grid painted on.

``fit_neutral_to_photos`` composes the stages, each in its own module: cameras from the
ChArUco board in both photos (photo_cameras) -> painted grid junctions and graph
(grid_detect) -> the head's outline in each photo (photo_outline) -> the generic head placed
in the board frame (photo_pose; redone from the outline when the grid's pose is off it; the
outline's starts, then one from the face's own features in the front photo (face_features),
are the fallbacks when a start labels poorly or its evidence refuses it, photo_starts) ->
iterate: label the junctions from the current model's projection (grid_label), triangulate
nodes seen twice and hold nodes seen once to their ray (photo_triangulate), hold the
occluding contour to the outline's rays (photo_outline), deform the generic Face smoothly
onto them -> the labelling checked (photo_checks: too few junctions labelled is refused, and
so is a fit whose grid lines next to labels lie off the paint or are squeezed from every
start: photo_evidence, once the kept start's islands have been moved a node along the grid
where that evidence says they were a node off: patch_shift) -> eyes, teeth, tongue, hair and
Transform centres carried along (carry_along) -> texture from both photos (photo_texture) ->
metrics.

The model frame is the generic head's, as for a scan: the rigid motion that best aligns the
fitted Face with the generic Face takes the board frame to model coordinates
(``board_to_model``), and the cameras are reported in both frames.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from fitting.photo.face_features import feature_miss
from fitting.photo.fit_steps import (bake_texture, best_start_rounds, calibrated, detect_photos, face_landmarks,
                                     feature_start, outline_vertices, place_generic, to_model_frame, vertices_allowed)
from fitting.photo.evidence import OFF_PAINT_PX
from fitting.photo.grid_detect import other_paint
from fitting.photo.rounds import default_unlabelled
from fitting.photo.lens import undistorted_photos
from fitting.photo.symmetry import MIRROR_WEIGHT, mirror_nodes
from fitting.photo.upscale import UPSCALE, camera_downscaled, mask_downscaled, points_downscaled, upscaled_photos
from fitting.neutral_fit import FitResult, fapu_metrics, working_skin
from headmodel.options import with_changes
from fitting.photo.checks import check_confidence, check_grid, check_junctions, check_labelling, check_outline
from headmodel.errors import InputError
from fitting.photo.pose import grid_model
from headmodel.camera import Camera
from headmodel.grid import generic_grid

__all__ = ["PhotoFitOptions", "PhotoFitResult", "fit_neutral_to_photos", "default_unlabelled"]


@dataclass
class PhotoFitResult(FitResult):
    """FitResult (scene, scan_to_model = board_to_model (4, 4), metrics, residual_mm,
    vertex_colors) plus: texture (H, W, 3) uint8 in the Face's texture layout or None;
    cameras {view: Camera in model coordinates}; labels {view: (J,) int64 grid-node index
    per junction or -1}; junctions {view: (J, 2) px}; grid_nodes (N,) int64 Face vertices;
    board_to_model (4, 4); paint {view: (H, W) bool detected paint}."""

    texture: np.ndarray | None = None
    cameras: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)
    junctions: dict = field(default_factory=dict)
    grid_nodes: np.ndarray | None = None
    board_to_model: np.ndarray | None = None
    paint: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PhotoFitOptions:
    """Settings of :func:`fit_neutral_to_photos` (meanings in its docstring)."""

    paths: object = None
    grid_edges: np.ndarray | None = None
    skin: str = "Face"
    spacing_px: object = (14.0, 10.0, 7.0, 7.0)
    single_view_weight: float = 0.5
    stiffness: float = 1.0
    texture: bool = True
    texture_size: int = 1024
    unlabelled: np.ndarray | None = None
    deformation: str = "biharmonic"
    seed_spacing_px: float = 12.0
    island_views: object = ("front",)
    outline_weight: float = 0.1
    outline_rounds: int = 2
    mirror_weight: float = MIRROR_WEIGHT
    progress: object = None


def fit_neutral_to_photos(scene_generic, feature_points: dict, front_img: np.ndarray, side_img: np.ndarray,
                          board_settings, cameras_json=None, options: PhotoFitOptions | None = None,
                          **changes) -> PhotoFitResult:
    """Fit the generic head to two gridded photos.

    scene_generic : the generic Scene (not modified); feature_points : label -> FeaturePoint
    front_img, side_img : (H, W, 3) uint8 RGB (alpha dropped); board_settings : the
    manifest's board (object or dict: squares_x, squares_y, square_mm, marker_mm, dictionary)
    cameras_json : dict or path with intrinsics per view ({"cameras": {"front": {"K": ...}}})
    paths : (front, side) file paths for messages; grid_edges : (G, 2) painted Face edges
    (default :func:`headmodel.grid.generic_grid`); spacing_px : one label/deform round per
    entry, labelling only nodes predicted at least that far (px) from the next: coarse to
    fine, so dense grid areas are labelled only once the model projects close to them; not
    below 7: nodes 6 px apart (under the nose) are one merged junction of the paint;
    unlabelled : (V,) bool Face vertices never labelled (default the generic head's 'ears'
    region: ear folds hide and crowd their grid, wrong labels there cost more than they give;
    and the Face's boundary, the cut at the neck: see :func:`rim_mask`);
    deformation : 'biharmonic' (default: soft biharmonic from the placed generic head,
    meeting points and rays), 'rbf' (thin-plate RBF of the node motion) or 'rbf+biharmonic'
    (the RBF first, then the biharmonic); the bench compares them;
    seed_spacing_px : nodes closer than this to the next start no labels of their own, they
    are reached by propagation along the photo's junction graph;
    island_views : views whose last labelling drops islands of fewer than MIN_ISLAND
    junctions that contradict the rest (``grid_islands.drop_islands``): a pair labelled one
    row off; the side photo sees much of its grid in short pieces, correct ones, so not there;
    outline_weight : weight of each occluding-contour vertex held to the ray through the
    photo's head outline (fitting.photo.outline; 0 leaves the outline out), in every round
    and in outline_rounds more deformations after the last labelling (the contour moves as
    the shape does);
    mirror_weight : weight of the depth target each node seen by one photo only gets from
    its triangulated mirror twin (default fitting.photo.symmetry.MIRROR_WEIGHT, where its
    study is; 0 leaves the far half the generic head's depth, for a markedly asymmetric face:
    subject.toml's ``symmetric = false``);
    progress : None or a callable taking one line, told when a refused fit is tried again.
    A fit refused along the paint its grid was found by (the default dark blue, or the
    colour found in the photo: grid_detect.detect_grid) is done once more along the other,
    and if refused again once more on the photos resampled finer (fitting.photo.upscale:
    its cameras, junctions and paint masks are returned in the photos' own pixels); the
    first accepted is kept (metrics['grid_paint_retried']: the first refusal, the paints and
    the resampling).
    InputError naming the photo when its board is unusable, its grid is not found, the
    best start's labels take up too few junctions, or the fitted grid contradicts the paint
    (fitting.photo.checks), along both paints (the first paint's refusal is the one told);
    metrics['confidence'] holds those figures and their headroom."""
    o = with_changes(PhotoFitOptions, options, changes)
    sec: dict[str, float] = {}
    images = {"front": _rgb(front_img), "side": _rgb(side_img)}
    names = {v: Path(p).name for v, p in zip(images, paths)} if (paths := o.paths) else None
    images, cameras_json, lens = undistorted_photos(images, cameras_json, board_settings)
    boards, cams = calibrated(images, board_settings, cameras_json, names, sec)
    photos = _Photos(images, names, boards, cams, lens)
    try:
        res, paint, first = _fit_both_paints(scene_generic, feature_points, photos, board_settings, o, sec,
                                             tell=o.progress)
        if paint is not None:
            res.metrics["grid_paint_retried"] = {"first_refusal": str(first), "paint": paint}
        return res
    except InputError as refused:
        res = _fit_finer(scene_generic, feature_points, photos, (board_settings, cameras_json), o, sec)
        if res is None:
            raise refused from None
        res.metrics["grid_paint_retried"]["first_refusal"] = str(refused)
        return res


def _fit_both_paints(scene_generic, feature_points: dict, photos, board_settings, o, sec: dict,
                     off_paint_px: float = OFF_PAINT_PX, tell=None):
    """(result, the paint it was fitted along or None for the one detect_grid takes, that
    one's refusal or None) of the fit along the paint detect_grid takes and, refused, along
    the other (the default dark blue or the colour found in the photo: on the second
    renderer each fits pairs the other refuses, docs/photo_study.md "Two paints"); raises
    the first refusal when both refuse.  tell: None or a callable told the retry in a line."""
    def fit(dets, outlines):
        return _fit_grid(scene_generic, feature_points, photos, dets, outlines, o, sec, off_paint_px=off_paint_px)

    dets, outlines = detect_photos(photos.images, photos.boards, board_settings, sec)
    try:
        return fit(dets, outlines), None, None
    except InputError as refused:
        other = {v: other_paint(d) for v, d in dets.items()}
        if tell is not None:
            tell(f"{refused}; fitting once more along the "
                 + ("paint found by its colour" if "found" in other.values() else "default dark-blue paint"))
        try:
            return fit(*detect_photos(photos.images, photos.boards, board_settings, sec, other)), other, refused
        except InputError:
            raise refused from None


def _fit_finer(scene_generic, feature_points: dict, photos, setup: tuple, o, sec: dict) -> PhotoFitResult | None:
    """The fit along both paints on the photos resampled UPSCALE times finer, after both
    refused on the photos as they are (a camera's thin lines thin into cleaner crossings
    there: fitting.photo.upscale, docs/photo_study.md "Photos resampled finer"), in the
    photos' own pixels; None when refused.  setup: (board_settings, cameras_json)."""
    board_settings, cameras_json = setup
    s = UPSCALE
    if o.progress is not None:
        o.progress(f"refused along both paints; fitting once more on the photos resampled {s:g} times finer")
    images, cameras_fine = upscaled_photos(photos.images, cameras_json, s)
    try:
        boards, cams = calibrated(images, board_settings, cameras_fine, photos.names, sec)
        fine = _Photos(images, photos.names, boards, cams, photos.lens)
        res, paint, _ = _fit_both_paints(scene_generic, feature_points, fine, board_settings, o, sec,
                                         off_paint_px=OFF_PAINT_PX * s)
    except InputError:
        return None
    res.metrics["grid_paint_retried"] = {"paint": paint or "auto", "photo_upscale": s}
    res.metrics["photo_upscale"] = s
    return _in_photo_pixels(res, s, {v: img.shape[:2] for v, img in photos.images.items()})


def _in_photo_pixels(res: PhotoFitResult, s: float, shapes: dict) -> PhotoFitResult:
    """res of photos resampled by s with its cameras, junctions and paint masks back in the
    photos' own pixels (shapes {view: (H, W)})."""
    cams = {v: camera_downscaled(c, s, (shapes[v][1], shapes[v][0])) for v, c in res.cameras.items()}
    return replace(res, cameras=cams,
                   junctions={v: points_downscaled(j, s) for v, j in res.junctions.items()},
                   paint={v: mask_downscaled(m, shapes[v]) for v, m in res.paint.items()})


@dataclass(frozen=True)
class _Photos:
    """The fit's calibrated photos: images {view: (H, W, 3) uint8} without lens distortion,
    names {view: file name} or None, boards and cams {view: ...} (fit_steps.calibrated) and
    lens (the distortion removed, lens.undistorted_photos)."""

    images: dict
    names: dict | None
    boards: dict
    cams: dict
    lens: dict


def _fit_grid(scene_generic, feature_points: dict, photos: _Photos, dets: dict, outlines: dict, o: PhotoFitOptions,
              sec: dict, off_paint_px: float = OFF_PAINT_PX) -> PhotoFitResult:
    """The fit of :func:`fit_neutral_to_photos` along one grid detection dets {view:
    GridDetection} (outlines {view: Outline} found with it); off_paint_px: the photos'
    distance (px) of a line off the paint (evidence.off_paint_shares)."""
    grid_edges, skin, spacing_px = o.grid_edges, o.skin, o.spacing_px
    single_view_weight, stiffness, texture = o.single_view_weight, o.stiffness, o.texture
    texture_size, unlabelled, deformation = o.texture_size, o.unlabelled, o.deformation
    seed_spacing_px, island_views, outline_weight = o.seed_spacing_px, o.island_views, o.outline_weight
    outline_rounds = o.outline_rounds
    images, names, boards, cams, lens = photos.images, photos.names, photos.boards, photos.cams, photos.lens
    check_junctions(dets, names)

    t = time.perf_counter()
    scene, ifs, Mskin, V0, F = working_skin(scene_generic, skin)
    edges = generic_grid(ifs, feature_points) if grid_edges is None else np.asarray(grid_edges, np.int64)
    gm = grid_model(edges, len(V0))
    allowed_vertices = vertices_allowed(unlabelled, F, len(V0))
    allowed = allowed_vertices[gm.nodes]
    on_outline = outline_vertices(scene, skin, V0, F, unlabelled)
    M0, pose_info = place_generic(scene, cams, dets, outlines, V0, F, edges, on_outline, outline_weight)
    sec["initial_pose_s"] = sec.get("initial_pose_s", 0.0) + time.perf_counter() - t
    # the face's own features: the last fallback start (they are not periodic like the grid, but
    # tried before the outline's starts they replaced better ones: docs/photo_study.md, "The
    # face's own features"), and afterwards a measure of where the fit put them
    fp_index = {k: p.vertex for k, p in feature_points.items() if p.node == skin and p.vertex is not None}
    marks, pose_info["face_features"] = face_landmarks(images["front"], dets["front"], cams["front"], M0, V0, sec)
    pose_info["alternatives"] = pose_info.get("alternatives", []) + [
        feature_start(cams["front"], M0, {k: V0[i] for k, i in fp_index.items()}, marks, pose_info["face_features"])]

    ctx = dict(scene=scene, skin=skin, V0=V0, F=F, cams=cams, dets=dets, outlines=outlines, gm=gm, allowed=allowed,
               allowed_vertices=allowed_vertices, on_outline=on_outline, spacing_px=spacing_px, seed_px=seed_spacing_px,
               island_views=island_views,
               w_single=single_view_weight, stiffness=stiffness, deformation=deformation,
               outline_weight=outline_weight, outline_rounds=outline_rounds, sec=sec,
               twin=mirror_nodes(V0, gm.nodes) if o.mirror_weight > 0 else None, mirror_weight=o.mirror_weight,
               off_paint_px=off_paint_px, progress=o.progress)
    sec.setdefault("label_s", 0.0)
    sec.setdefault("deform_s", 0.0)
    # the grid's own pose first, or the outline's when the grid's is off the outline; the
    # others (outline starts) run only when the first's labels cover poorly (a start one
    # column off leaves a cheek unlabelled or wrongly labelled): photo_starts.best_start
    # the cover counts the junctions that are crossings, not a spur's branch point along a line
    counted = {v: ~d.along_line if d.along_line is not None else np.ones(len(d.points), bool) for v, d in dets.items()}
    (M0, rest, Vcur, labels, report), tried = best_start_rounds(M0, pose_info, ctx, counted, sec)
    check_grid(labels, dets, names)
    report["labelling"] = check_labelling(labels, {v: int(c.sum()) for v, c in counted.items()}, names, tried,
                                          counted=counted)
    report["labelling"]["junctions_along_lines"] = {v: int((~c).sum()) for v, c in counted.items()}
    check_outline(report["outline_px"], names)
    report["confidence"] = check_confidence(*report.pop("evidence"), names)
    if marks is not None:
        report["face_features"] = feature_miss(cams["front"], {k: Vcur[i] for k, i in fp_index.items()}, marks)
    A, how = to_model_frame(scene, ifs, skin, Mskin, M0, V0, Vcur, sec)
    tex, colors = bake_texture(ifs, Vcur, cams, images, dets, texture_size, sec) if texture else (None, None)

    cams_model = {v: _camera_in(c, A) for v, c in cams.items()}
    metrics = _metrics(boards, cams_model, dets, labels, report, gm, A, how)
    metrics.update(fapu_metrics(scene, feature_points))
    metrics["lens_distortion_removed"] = lens
    metrics["stage_seconds"] = {k: round(v, 3) for k, v in sec.items()}
    metrics["total_seconds"] = round(sum(sec.values()), 3)
    return PhotoFitResult(scene, A, metrics, None, colors, tex, cams_model, labels,
                          {v: d.points for v, d in dets.items()}, gm.nodes, A,
                          {v: d.mask for v, d in dets.items()})


def _rgb(img: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 from gray, RGB or RGBA."""
    a = np.asarray(img)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    return np.ascontiguousarray(a[..., :3]).astype(np.uint8)


def _camera_in(cam, A: np.ndarray):
    """The Camera (board frame) re-expressed for model coordinates X_m = A X_b."""

    R = cam.R @ A[:3, :3].T
    return Camera(cam.K, R, cam.t - R @ A[:3, 3], cam.width, cam.height, cam.near, cam.far)


def _metrics(boards, cams_model, dets, labels, report, gm, A, how) -> dict:
    cams = {}
    for v, b in boards.items():
        s = b.summary()
        c = cams_model[v]
        s.update({"R_model": c.R.tolist(), "t_model_mm": c.t.tolist(), "center_model_mm": c.center.tolist()})
        cams[v] = s
    rms = [c["reprojection_rms_px"] for c in cams.values()]
    labelled = {v: int((lab >= 0).sum()) for v, lab in labels.items()}
    union = set()
    for lab in labels.values():
        union |= set(lab[lab >= 0].tolist())
    return {
        "cameras": cams,
        "board_reprojection_rms_px": float(max(rms)),
        "grid_junctions": {v: int(len(d.points)) for v, d in dets.items()},
        # which paint the grid was found by: the default test, or a colour found in the photo
        "grid_paint": {v: "dark blue (default)" if d.paint_direction is None else
                       "found: RGB direction " + " ".join(f"{x:+.2f}" for x in d.paint_direction)
                       for v, d in dets.items()},
        "grid_junctions_labelled": labelled,
        "grid_junctions_labelled_share": {v: labelled[v] / max(1, len(dets[v].points)) for v in dets},
        "grid_nodes": int(len(gm.nodes)),
        "grid_nodes_labelled_share": len(union) / max(1, len(gm.nodes)),
        **report,
        "board_to_model": A.tolist(),
        "carried_meshes": how,
    }
