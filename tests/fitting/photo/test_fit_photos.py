"""The whole photo fit on a synthetic subject (synth): cameras, labels, shape, texture.

One subject (seed 1, front + side photos 2000 x 1500) is made once for the module; the
numbers are the issue's targets."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from headmodel.errors import InputError
from helpers.photo_truth import fit_synthetic_photos, label_accuracy, load_truth, shape_errors


@pytest.fixture(scope="module")
def subject(tmp_path_factory):
    from helpers.photo_truth import photo_subject

    return photo_subject(tmp_path_factory.mktemp("synth"), 1)[0]


@pytest.fixture(scope="module")
def fitted(subject):
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], board, subject / "photos" / "cameras.json",
                                paths=(subject / "photos" / "front.png", subject / "photos" / "side.png"))
    return res, load_truth(subject), imgs


def test_cameras_and_board_reprojection(fitted):
    res, truth, _ = fitted
    m = res.metrics
    assert m["board_reprojection_rms_px"] <= 1.0
    for view in res.cameras:
        assert m["cameras"][view]["reprojection_max_px"] <= 1.0
    # the model frame is the fit's own choice, so compare the two cameras' relative pose
    rel = res.cameras["side"].R @ res.cameras["front"].R.T
    rel_t = truth["cams"]["side"].R @ truth["cams"]["front"].R.T
    ang = np.degrees(np.arccos(np.clip((np.trace(rel.T @ rel_t) - 1) / 2, -1, 1)))
    assert ang < 0.1
    base = np.linalg.norm(res.cameras["side"].center - res.cameras["front"].center)
    base_t = np.linalg.norm(truth["cams"]["side"].center - truth["cams"]["front"].center)
    assert abs(base - base_t) < 2.0


def test_labels_are_right_where_given(fitted):
    from fitting.photo.fit_photos import default_unlabelled

    res, truth, _ = fitted
    F = truth["scene"].node("Face").triangles()
    ears = default_unlabelled(F, len(truth["scene"].node("Face").points))[truth["nodes"]]
    acc = {v: label_accuracy(res.labels[v], res.junctions[v], truth, v, exclude=ears) for v in ("front", "side")}
    # the target; this subject measures 0.991 / 1.000 under all three kernel sets
    # (bench/photo_kernel_spread.py 1), seeds 1-12 0.985-1.000 / 0.972-1.000 (docs/photo_study.md):
    # two labels of margin on the front (docs/thresholds_fitting.md)
    assert acc["front"]["correct_share"] >= 0.98, acc
    assert acc["side"]["correct_share"] >= 0.98, acc
    assert acc["front"]["resolvable_labelled_share"] >= 0.65, acc
    assert acc["side"]["resolvable_labelled_share"] >= 0.6, acc
    assert acc["front"]["junction_error_px_median"] <= 1.0


def test_shape_meets_the_targets(fitted, subject):
    res, truth, _ = fitted
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0, e
    assert e["face_fit_to_truth_mm_p95"] <= 3.0, e
    assert e["feature_point_error_mm_median"] <= 2.0, e
    # same node names and Face vertex order as the generic head
    assert len(res.scene.node("Face").points) == len(truth["scene"].node("Face").points)
    assert {"LeftEye", "RightEye", "Tongue"} <= set(res.scene.names())


def test_a_right_fit_is_accepted_and_reports_its_confidence(fitted):
    """Seed 1 (PNG): its grid lines next to labels lie on the paint (front 1.8 %, side 0.5 %
    off) and one chain of 2066 is squeezed: accepted with most of the bounds left (headroom
    0.75; right fits of seeds 1-14: 0.37-0.92 on PNG, docs/photo_study.md)."""
    c = fitted[0].metrics["confidence"]
    assert c["headroom"] >= 0.5, c
    assert c["squeezed"]["chains"] <= 2 and c["off_paint"]["front"]["chains"] >= 300, c



def test_a_right_fit_puts_the_eyes_mouth_and_nose_on_the_front_photo_s_landmarks(fitted):
    """The face's own features (MediaPipe's face mesh on the photo with its paint inpainted)
    against where the fit put feature points 3.7/3.8/3.11/3.12, 8.3/8.4 and 9.3: the largest
    miss 1.7-6.6 % of the eye span over the 49 accepted fits of docs/photo_study.md's format
    study (seed 1 PNG 2.7 %); a fit a row (10 mm) off misses by about 11 %."""
    ff = fitted[0].metrics["face_features"]
    assert ff["largest_share"] < 0.10, ff
    assert fitted[0].metrics["initial_pose"]["face_features"]["landmarks"] == 7


def test_the_cover_leaves_out_the_few_junctions_along_a_line(fitted):
    """The synthetic photos' lines are clean: few of their junctions are a spur's branch point
    along a line (seed 1: 9 of 310 front, 6 of 187 side; 292 of 6760 over seeds 1-14,
    docs/photo_study.md "Spurs"), which the labelling's shares leave out of both sides."""
    m = fitted[0].metrics
    along, n = m["labelling"]["junctions_along_lines"], m["grid_junctions"]
    for v in ("front", "side"):
        assert 0 < along[v] <= 0.05 * n[v], (v, along, n)


def test_the_far_half_takes_its_depth_from_the_near_half_s_mirror_image_by_default(fitted):
    """fitting.photo.symmetry.MIRROR_WEIGHT: nodes only the front photo sees get their
    triangulated twin's reflected depth (seed 1: 68 such targets in the last round; none with
    mirror_weight=0, docs/photo_study.md "The far half's depth"), and the labelled cover
    counted on the labelable face alone is reported (a right fit labels most of it)."""
    m = fitted[0].metrics
    assert m["mirror_targets"] >= 20, m.get("mirror_targets")
    for v, d in m["face_cover"].items():
        assert 0.5 * m["grid_junctions"][v] <= d["junctions"] <= m["grid_junctions"][v], (v, d)
        assert d["share"] >= 0.5, (v, d)


def test_texture_shows_skin_not_paint(fitted):
    from fitting.photo.grid_detect import paint_mask
    from fitting.photo.texture import texel_surface

    res, _, imgs = fitted
    face = res.scene.node("Face")
    tri, _ = texel_surface(face.tex_points, face.tex_triangles(), res.texture.shape[0])
    covered = tri >= 0
    painted = paint_mask(res.texture) & covered
    assert painted.sum() / covered.sum() < 0.003
    # the photos do have paint: the detection mask covers a few per cent of the head
    assert res.paint["front"].mean() > 0.005


def test_photo_without_a_board_is_refused(subject):
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    front = iio.imread(subject / "photos" / "front.png")
    grey = np.full_like(front, 120)
    with pytest.raises(InputError, match=r"side\.png: no usable ChArUco board: found 0 markers"):
        fit_neutral_to_photos(scene, fps, front, grey, {}, None, paths=("front.png", "side.png"))


def test_photo_without_a_grid_is_refused(subject):
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
    front = iio.imread(subject / "photos" / "front.png")
    side = np.ascontiguousarray(iio.imread(subject / "photos" / "side.png")[..., :3])
    # paint the grid out of the side photo (washing out its blue leaves grey lines that still
    # match, once the outline places the head well)
    import cv2

    from fitting.photo.grid_detect import paint_mask

    m = cv2.dilate(paint_mask(side).astype(np.uint8), np.ones((5, 5), np.uint8))
    side = cv2.inpaint(side, m, 3, cv2.INPAINT_TELEA)
    with pytest.raises(InputError, match=r"side\.png: the painted grid was not found"):
        fit_neutral_to_photos(scene, fps, front, side, board, subject / "photos" / "cameras.json",
                              paths=("front.png", "side.png"), texture=False)


def test_the_fitted_silhouette_meets_the_photos_outlines(fitted):
    m = fitted[0].metrics
    # px from the Face's occluding contour to the head's outline in each photo; the grid
    # alone (outline_weight=0) leaves them 2.9 px (front) and 1.8 px (side) off
    for v in ("front", "side"):
        assert m["outline_px"][v]["n"] >= 15, m["outline_px"]
        assert m["outline_px"][v]["median"] < 0.5, m["outline_px"]
        assert m["outline_px"][v]["median"] < 0.3 * m["outline_px_initial_pose"][v]["median"]
    assert m["initial_pose"]["outline_refit"] is False


def test_jpeg_photos_fit_like_png(tmp_path):
    """Seed 4 as the subject's own writer stores it in JPEG, quality 90, 4:2:0 chroma (the
    issue's case: its side photo was refused, 27 junctions matched).  Over seeds 1-12 at q90
    (docs/photo_study.md, "File formats") all fit, face median 0.28-0.73 mm, p95 1.26-3.00;
    the bounds are those worsts with a margin (1.0 and 3.5 mm).  Measured here under the three
    kernel sets (bench/photo_kernel_spread.py 4 --jpeg 90): 0.31 / 1.68-1.76 mm, labels right
    0.991 / 1.000."""
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(tmp_path, 4, jpeg_quality=90)
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0 and e["face_fit_to_truth_mm_p95"] <= 3.5, e
    assert acc["front"] >= 0.95 and acc["side"] >= 0.95, acc


def test_a_grid_in_black_eyeliner_fits_like_blue(tmp_path):
    """Seed 2 with its grid painted black, as JPEG q90 4:2:0: the fixed dark-blue test finds
    no junction in such photos (it refused every non-bluish paint); the paint is found by its
    colour instead.  Over the paint study's 36 non-blue fits (6 paints x seeds 1-3 x PNG and
    JPEG; docs/photo_study.md, "Paint colours") face median 0.22-0.49 mm, p95 1.11-1.88; the
    bounds are the JPEG test's above (1.0 and 3.5 mm), which hold those with a margin."""
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(tmp_path, 2, jpeg_quality=90,
                                                                      paint_color=(0.04, 0.04, 0.05))
    assert all(p.startswith("found") for p in res.metrics["grid_paint"].values()), res.metrics["grid_paint"]
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0 and e["face_fit_to_truth_mm_p95"] <= 3.5, e
    assert acc["front"] >= 0.95 and acc["side"] >= 0.95, acc


def test_a_shirt_and_shoulders_in_view_fit_like_bare(tmp_path):
    """Seed 2 in a purple shirt (synth.clothing), shoulders to the bottom edge: before, the
    shirt's edge gave 38 extra junctions (the strict blue test takes a step edge for a line)
    and the wall model bent towards the shirt, which emptied the head mask; the side photo was
    refused.  With clothing over seeds 1-6 (docs/photo_study.md, "Framing"): all fitted, face
    median 0.21-0.37 mm, p95 1.06-2.20; the bounds are the JPEG test's (1.0 and 3.5 mm)."""
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(tmp_path, 2, clothing=True)
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0 and e["face_fit_to_truth_mm_p95"] <= 3.5, e
    assert acc["front"] >= 0.95 and acc["side"] >= 0.95, acc
    for v in ("front", "side"):
        assert res.metrics["outline_px"][v]["median"] < 0.5, res.metrics["outline_px"]


def test_a_face_wider_than_the_paint_suggests_is_placed_by_the_start_search(tmp_path, monkeypatch):
    """Seed 6 with the paint found by the fixed colour test alone (``learn=False``): the
    moments place the head 8 % too small and too far back, and before the start search
    (fitting.photo.pose_search) its chamfer pose locked one column off (front labels 0.57
    right, face p95 7.3 mm) and needed the outline to send it back; without the outline it was
    refused.  The search moves the start 17 mm (cost 19.5 -> 15.1), the grid's own pose then
    lies 4.5 px off the outline (no refit), and the fit is right with the outline and without
    it.  Measured before the mirror prior: front 0.982 / 0.982 right, side 1.000, face 0.26 /
    1.28 mm (without the outline 0.29 / 1.63), feature points 0.86 / 0.82 mm.  Seed 6 is the
    most asymmetric of the synthetic people 1-14, whose far half the mirror prior (the default
    since 25 Dec) costs most (docs/photo_study.md "Mirror prior": 1.17 -> 3.03 mm p95 on its
    PNG photos): here 0.40 / 2.93 mm, front 0.98 right, and 3.11 / 3.13 mm when the junctions
    were found on a skeleton with its spurs cut (tried, docs/photo_study.md "Spurs"); so the
    p95 bound is the JPEG test's 3.5 mm."""
    import functools

    import fitting.photo.fit_steps as fit_steps
    import fitting.photo.grid_detect as grid_detect
    from fitting.photo.fit_photos import default_unlabelled, fit_neutral_to_photos

    monkeypatch.setattr(fit_steps, "detect_grid", functools.partial(grid_detect.detect_grid, learn=False))

    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(tmp_path, 6)
    pose = res.metrics["initial_pose"]
    assert pose["search_cost"] < pose["search_cost_start"] and np.linalg.norm(pose["search_shift_mm"]) > 5.0
    assert pose["starts_tried"] == 1
    assert acc["front"] >= 0.96 and acc["side"] >= 0.98, acc
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0, e
    assert e["face_fit_to_truth_mm_p95"] <= 3.5 and e["feature_point_error_mm_median"] <= 2.0, e
    # without the outline the grid alone now places it right too
    res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                subject / "photos" / "cameras.json", texture=False, outline_weight=0.0,
                                paths=("front.png", "side.png"))
    ears = default_unlabelled(truth["scene"].node("Face").triangles(),
                              len(truth["scene"].node("Face").points))[truth["nodes"]]
    assert label_accuracy(res.labels["front"], res.junctions["front"], truth, "front",
                          exclude=ears)["correct_share"] >= 0.96
    assert shape_errors(res, truth, subject / "truth")["face_fit_to_truth_mm_median"] <= 1.0


def test_a_fit_whose_labels_cover_too_little_is_refused_not_returned(subject, monkeypatch):
    """The fit's own check (fitting.photo.checks.check_labelling) runs on the start kept:
    with the bar raised above what seed 1 covers (0.69 of its junctions), the fit refuses
    and names the photo that labels worst, instead of returning a face."""
    import fitting.photo.checks as checks
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    monkeypatch.setattr(checks, "MIN_COVER", 0.95)
    scene, fps = load_generic_head()
    board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    with pytest.raises(InputError, match=r"(front|side)\.png: the grid could not be matched reliably"):
        fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], board, subject / "photos" / "cameras.json",
                              paths=("front.png", "side.png"), texture=False)


def test_a_face_tilted_against_the_generic_head_is_placed_by_its_profile(tmp_path):
    """Seed 8: its face is pitched ~7 degrees against the generic head's (and 8 % shorter);
    the grid's chamfer pose lay 23 px off the outlines, and the outline fit, with size and
    position only, still 13 mm off: front labels 0.64, side 0.20, feature points 7.2 mm,
    passed silently.  The outline fit now turns the head about its left-right axis too.
    The side view has only ~75 labels, so one label is 1.3 % of its share, and which of the
    few near-ties flip depends on the CPU's kernels: measured over three kernel sets (and
    one other CPU) side 0.921-0.972, feature points 1.43-1.97 mm; since the photo fit's
    head-mask and junction changes, on an AVX-512 EPYC, front 0.945-0.975 and side 1.0
    (docs/thresholds.md).  The bounds sit below that spread with a margin of about two labels
    and 0.5 mm, and far from the failure they guard (front 0.64, side 0.20, feature points 7.2 mm)."""
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(tmp_path, 8)
    assert res.metrics["initial_pose"]["outline_refit"] is True
    assert acc["front"] >= 0.93 and acc["side"] >= 0.90, acc
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0, e
    assert e["face_fit_to_truth_mm_p95"] <= 3.0 and e["feature_point_error_mm_median"] <= 2.5, e
