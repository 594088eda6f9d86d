"""The stages of :func:`fitting.photo.fit_photos.fit_neutral_to_photos`, each timed into ``sec``
{stage: seconds} under the stage's name."""

from __future__ import annotations

import time

import numpy as np

from fitting.photo.rounds import fit_rounds, grow_mask, occluder, refit_labels, rim_mask, unlabelled_mask
from fitting.photo.patch_shift import best_translation
from fitting.neutral_fit import move_all_but
from fitting import carry_along
from fitting.photo import evidence, starts as photo_starts
from fitting.photo.cameras import board_spec, calibrate_pair
from fitting.photo.checks import (MIN_COVER, MIN_VIEW_COVER, check_board, check_junctions, confidence_headroom,
                                  labelling_shares)
from fitting.photo.face_features import feature_pose, front_landmarks
from fitting.photo.grid_detect import detect_grid, junctions_outside
from fitting.photo.outline import (away_from_parts, board_area, board_quad_px, head_mask, lined_area, photo_outlines,
                                   thin_lines)
from fitting.photo.pose import head_mesh, initial_pose
from fitting.photo.texture import photo_texture, texel_colors_at_vertices
from fitting.rigid import invert, transform_points, umeyama
from headmodel.geometry import vertex_normals

__all__ = ["read_photos", "calibrated", "detect_photos", "vertices_allowed", "outline_vertices", "place_generic", "face_landmarks",
           "feature_start", "best_start_rounds", "fit_evidence", "to_model_frame", "bake_texture", "MAX_MOVES", "MIN_GAIN"]

MAX_MOVES = 5
"""Patches moved at most, one after another, in a fit its evidence refused (each move a search
over every island: about 10-25 s)."""

MIN_GAIN = 0.05
"""How much a move must raise the evidence's headroom (fitting.photo.checks.confidence_headroom:
1 nothing off, 0 at the bound) over the refit of the labels unmoved to be taken: about one
and a half of a front photo's ~400 judged grid lines put back on the paint (docs/photo_study.md
"A patch moved a node along the grid")."""


def read_photos(images: dict, board_settings, cameras_json, names, sec: dict):
    """boards {view: calibrated board}, cams {view: Camera (board frame)}, dets {view: grid
    detection (junctions, paint mask, centre lines)} and outlines {view: photo_outline.Outline}
    of the photos images {view: (H, W, 3) uint8}.  InputError naming the photo (names
    {view: file name} or None) when its board is unusable, its camera model does not fit the
    board (checks.check_board) or its grid has too few junctions."""

    boards, cams = calibrated(images, board_settings, cameras_json, names, sec)
    dets, outlines = detect_photos(images, boards, board_settings, sec)
    check_junctions(dets, names)
    return boards, cams, dets, outlines


def calibrated(images: dict, board_settings, cameras_json, names, sec: dict):
    """(boards, cams) of :func:`read_photos`: its InputError when a board is unusable or
    contradicts its camera model."""

    t = time.perf_counter()
    boards = calibrate_pair(images, board_settings, cameras_json, names)
    check_board(boards, names)
    sec["calibration_s"] = time.perf_counter() - t
    return boards, {v: b.camera for v, b in boards.items()}


def detect_photos(images: dict, boards: dict, board_settings, sec: dict, paint: dict | None = None):
    """(dets, outlines) of :func:`read_photos` for photos whose boards are calibrated, not yet
    checked (checks.check_junctions); paint {view: grid_detect.detect_grid's paint} (None:
    'auto' in every view)."""

    t = time.perf_counter()
    square_mm = board_spec(board_settings).square_mm
    # the paint's colour is looked for within the head (picked out by its thin lines) without
    # the board, and taken instead of the default dark blue when that finds too few junctions
    # or clearly fewer; no junction is kept on the board (its markers' edges cross like painted
    # lines) nor where no line of any colour shows (a dark shirt's or black hair's noise)
    dets = {}
    for v, img in images.items():
        quad, lines = board_quad_px(boards[v].camera, boards[v].obj, square_mm), thin_lines(img)
        dets[v] = junctions_outside(detect_grid(img, paint_region=head_mask(img, quad, lines),
                                                paint=(paint or {}).get(v, "auto")),
                                    board_area(img.shape, quad) | ~lined_area(lines))
    sec["grid_detect_s"] = sec.get("grid_detect_s", 0.0) + time.perf_counter() - t
    t = time.perf_counter()
    outlines = photo_outlines(images, boards, board_settings, dets)
    sec["outline_s"] = sec.get("outline_s", 0.0) + time.perf_counter() - t
    return dets, outlines


def vertices_allowed(unlabelled, F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool Face vertices whose grid may be labelled: not in unlabelled (n,) bool, or by
    default not in the grown 'ears' region nor on the Face's rim (F (f, 3))."""
    never = grow_mask(unlabelled_mask(unlabelled, n), F, 2) | rim_mask(F, n) if unlabelled is None \
        else unlabelled_mask(unlabelled, n)
    return ~never


def outline_vertices(scene, skin: str, V0: np.ndarray, F: np.ndarray, unlabelled) -> np.ndarray:
    """(n,) bool Face vertices V0 (n, 3), F (f, 3) that may meet the photos' outline."""

    # the outline may use the neck's sides, not the cut at its bottom
    on_outline = ~(grow_mask(unlabelled_mask(unlabelled, len(V0)), F, 2) | grow_mask(rim_mask(F, len(V0)), F, 1))
    on_outline &= away_from_parts(V0, *occluder(scene, skin, np.eye(4)))
    return on_outline


def place_generic(scene, cams, dets, outlines, V0: np.ndarray, F: np.ndarray, edges: np.ndarray,
                   on_outline: np.ndarray, outline_weight: float):
    """(M0 (4, 4) generic Face -> board frame, pose_info dict) from photo_pose.initial_pose
    of the Face V0 (n, 3), F (f, 3) with its painted edges (G, 2), the whole head of scene
    hiding what it hides, and the outline unless outline_weight is 0."""

    Vo, Fo, pose_info = *head_mesh(scene), {}
    M0 = initial_pose(cams, {v: d.skel for v, d in dets.items()}, V0, vertex_normals(V0, F), edges, (Vo, Fo),
                      outline=(outlines, on_outline) if outline_weight > 0 else None, info=pose_info)
    return M0, pose_info


def face_landmarks(image: np.ndarray, det, cam, M0: np.ndarray, V0: np.ndarray, sec: dict):
    """(landmarks {FP label: (2,) px} or None, info): the face's own features in the front
    photo image (H, W, 3) uint8 (fitting.photo.face_features.front_landmarks), looked for
    where the start pose M0 (4, 4) puts the generic Face V0 (n, 3) in cam's view, with the
    paint of the grid detection det inpainted away.  info: how many were found, or why none
    could be looked for (no MediaPipe in this install: make setup adds it)."""

    t = time.perf_counter()
    uv, depth = cam.project(transform_points(M0, V0))
    uv = uv[depth > 0]
    box = (*uv.min(axis=0), *uv.max(axis=0)) if len(uv) else (0, 0, 0, 0)
    try:
        marks = front_landmarks(image, det.mask, box)
    except ImportError as e:
        return None, {"unavailable": str(e)}
    sec["face_features_s"] = sec.get("face_features_s", 0.0) + time.perf_counter() - t
    return marks, {"landmarks": 0 if marks is None else len(marks)}


def feature_start(cam, M0: np.ndarray, points: dict, marks, info: dict):
    """A function of no arguments giving the start pose (4, 4) from the front photo's
    landmarks marks ({FP label: (2,) px} or None: then it gives None) and the Face's feature
    points {FP label: (3,) model mm}, about the grid's start M0 (4, 4) (fitting.photo.
    face_features.feature_pose); info['start_residual_px'] gets its residual."""

    def start():
        found = None if marks is None else feature_pose(cam, M0, points, marks)
        info["start_residual_px"] = None if found is None else round(found[1], 2)
        return None if found is None else found[0]
    return start


def best_start_rounds(M0: np.ndarray, pose_info: dict, ctx: dict, counted: dict, sec: dict):
    """The label/deform rounds (fit_photos._rounds, shared state ctx) from the start M0 (4, 4)
    and, only when its labels cover poorly or its evidence refuses it (fit_evidence), from
    pose_info's alternatives (photo_starts.best_start).  counted {view: (J,) bool}: the
    junctions the cover counts (not those along a line: grid_detect.GridDetection.along_line).
    returns ((M0, rest (n, 3), Vcur (n, 3), labels {view: (J,)}, report) of the start kept,
    number of starts tried); report['initial_pose'] holds pose_info, the starts tried and
    each one's cover; report['evidence'] the kept start's (off_paint, squeezed)."""

    runs, covers, face_covers = [], [], []

    def run(M):
        runs.append(M)
        # every start but the grid's own is first deformed onto the outline alone
        rest, Vcur, labels, report = fit_rounds(M, {**ctx, "pre_outline": pose_info.get("outline_refit", False)
                                                    or len(runs) > 1})
        report["evidence"], report["face_cover"] = fit_evidence(ctx, M, rest, Vcur, labels)
        face_covers.append({v: round(d["share"], 3) for v, d in report["face_cover"].items()})
        return rest, Vcur, labels, report

    def passes(result) -> bool:
        return confidence_headroom(*result[3]["evidence"])[1] >= 0

    (M0, rest, Vcur, labels, report), tried = photo_starts.best_start(
        [M0] + pose_info.pop("alternatives", []), run, {v: int(c.sum()) for v, c in counted.items()},
        photo_starts.GOOD_COVER, sec=sec, covers=covers, passes=passes, counted=counted)
    report["initial_pose"] = {**pose_info, "starts_tried": tried, "start_covers": covers,
                              "start_face_covers": face_covers}
    total, per = labelling_shares(labels, {v: int(c.sum()) for v, c in counted.items()}, counted)
    # a labelling the checks refuse for its cover anyway is not worth the moves' refits
    # (second renderer seed 7: 13 min spent in vain on a refusal)
    if not passes((rest, Vcur, labels, report)) and total >= MIN_COVER and min(per.values()) >= MIN_VIEW_COVER:
        Vcur, labels, report = _patch_moved(ctx, M0, rest, Vcur, labels, report)
    return (M0, rest, Vcur, labels, report), tried


def _patch_moved(ctx: dict, M0: np.ndarray, rest: np.ndarray, Vcur: np.ndarray, labels: dict, report: dict):
    """(Vcur, labels, report) of the kept start, refused by its evidence, with the islands
    moved one node along the grid that its evidence says were a node off (fitting.photo.
    patch_shift: the rounds' fixed point of a patch a node off), or as they were.  Moves are
    taken one after another, each the best of a search over every island, while the best
    beats the same refit of the labels unmoved by MIN_GAIN (a second patch a node off shows
    once the first is back); at most MAX_MOVES; kept only when the last is accepted.
    report['patch_moved'] says which islands moved and the headroom before and after (its
    seconds: sec['patch_shift_s'])."""
    t = time.perf_counter()
    before = confidence_headroom(*report["evidence"])[1]
    if ctx.get("progress") is not None:
        ctx["progress"](f"the fitted grid's lines lie off the paint (headroom {before:.2f}); moving patches of its "
                        "labels a node along the grid")
    moves, state, room_now = [], (Vcur, labels, report), before

    def judge(trial: dict):
        V2, l2, rep = refit_labels(M0, ctx, rest, state[0], trial)
        ev, cover = fit_evidence(ctx, M0, rest, V2, l2)
        return confidence_headroom(*ev)[1], sum(int((x >= 0).sum()) for x in l2.values()), (V2, l2, rep, ev, cover)

    for _ in range(MAX_MOVES):
        # a move is judged against the same refit of the labels unmoved: the refit's own
        # rounds move the headroom by up to 0.3 on the second renderer
        null_room = judge(state[1])[0]
        found = best_translation(state[1], {v: d.edges for v, d in ctx["dets"].items()}, ctx["gm"].adj,
                                 ctx["allowed"], judge, at_least=null_room + MIN_GAIN)
        if found is None:
            break
        room_now, (V2, l2, rep, ev, cover), info = found
        state = (V2, l2, {**state[2], **rep, "evidence": ev, "face_cover": cover})
        moves.append({**info, "headroom": round(room_now, 3)})
    ctx["sec"]["patch_shift_s"] = ctx["sec"].get("patch_shift_s", 0.0) + time.perf_counter() - t
    if not moves or room_now < 0:
        return Vcur, labels, report
    Vcur, labels, report = state
    report["patch_moved"] = {"moves": moves, "headroom_before": round(before, 3), "headroom": moves[-1]["headroom"]}
    return Vcur, labels, report


def fit_evidence(ctx: dict, M0: np.ndarray, rest: np.ndarray, Vcur: np.ndarray, labels: dict):
    """((off_paint, squeezed), face_cover) of fitting.photo.evidence for the fit Vcur (n, 3) of
    the start M0 (4, 4), the placed generic rest (n, 3) and labels {view: (J,)}, the fitted
    head's occluder built once for both; ctx the fit's shared state (its seconds go to
    sec['evidence_s'])."""

    t = time.perf_counter()
    occ_V, occ_F, face_rows = occluder(ctx["scene"], ctx["skin"], M0)
    occ_V[face_rows] = Vcur
    dets, cams, gm, allowed = ctx["dets"], ctx["cams"], ctx["gm"], ctx["allowed"]
    off = evidence.off_paint_shares(cams, {v: d.skel for v, d in dets.items()}, labels, Vcur, ctx["F"],
                                    (occ_V, occ_F), gm, allowed,
                                    off_px=ctx.get("off_paint_px", evidence.OFF_PAINT_PX))
    sq = evidence.squeezed(rest, Vcur, gm, allowed, labels)
    cover = evidence.face_cover(cams, {v: d.points for v, d in dets.items()}, labels, Vcur, ctx["F"], (occ_V, occ_F),
                                ctx["allowed_vertices"])
    ctx["sec"]["evidence_s"] = ctx["sec"].get("evidence_s", 0.0) + time.perf_counter() - t
    return (off, sq), cover


def to_model_frame(scene, ifs, skin: str, Mskin: np.ndarray, M0: np.ndarray, V0: np.ndarray,
                    Vcur: np.ndarray, sec: dict):
    """(A (4, 4) board frame -> model frame, how {mesh: how it was carried}): the fit Vcur
    (n, 3) (board frame) written into ifs (the skin's geometry, Mskin (4, 4) its world
    matrix) in model coordinates, the rest of scene moved and carried along from the generic
    Face V0 (n, 3) placed by M0 (4, 4)."""

    t = time.perf_counter()
    A = umeyama(Vcur, V0, with_scale=False)               # board frame -> model frame
    Vfit = transform_points(A, Vcur)
    ifs.points = transform_points(invert(Mskin), Vfit)
    AS = A @ M0
    move_all_but(scene, skin, AS)
    how = carry_along.carry_scene(scene, skin, transform_points(AS, V0), Vfit)
    sec["carry_along_s"] = time.perf_counter() - t
    return A, how


def bake_texture(ifs, Vcur: np.ndarray, cams: dict, images: dict, dets: dict, size: int, sec: dict):
    """(texture (size, size, 3) uint8 in the skin's texture layout, vertex colours (n, 3)
    float64 in [0, 1]) of the fit Vcur (n, 3) from both photos, the detected paint left out."""

    t = time.perf_counter()
    tex = photo_texture(ifs, Vcur, cams, images, {v: d.mask for v, d in dets.items()}, size=size)
    colors = texel_colors_at_vertices(ifs, tex)
    sec["texture_s"] = time.perf_counter() - t
    return tex, colors
