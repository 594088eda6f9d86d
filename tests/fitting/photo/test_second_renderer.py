"""The photo fit on photos from a second renderer (tests/helpers/foreign_render.py: another
head, paint, light and camera model than synth.photos), an ICT-FaceKit identity with the grid
painted on (issue 18).  Needs the optional ICT corpus; skipped, saying so, without it.

What is asserted is what holds on every seed of bench/photo_foreign_study.py (docs/
photo_study.md, "Another renderer"): the board calibrates the unknown cameras; a fit is
either refused with one line naming a photo or accepted within 2 mm (median) of the person.
How many are fitted, and how well, is the study's to measure, not a test's.
"""

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from helpers.corpora import corpus_file
from helpers.foreign_scene import ForeignLook
from helpers.foreign_subjects import BOARD, foreign_errors, ict_painted_head, write_foreign_subject
from helpers.ict_family import ICT_FILE, load_ict

LOOK = ForeignLook(size=(1800, 1200))
# the board's corners off the calibrated camera, and its focal length off the truth, on seeds
# 0-5 at this look: 0.08-0.14 px and up to 2.2 % (the principal point, 1 % off the centre
# in these cameras, is held at the centre); bounds with a margin of about 2
MAX_RMS_PX, MAX_FOCAL_ERROR = 0.3, 0.04


@pytest.fixture(scope="module", params=[1, 2])
def photographed(request, tmp_path_factory):
    ict = load_ict(corpus_file(*ICT_FILE))
    tmp = tmp_path_factory.mktemp(f"foreign{request.param}")
    head = ict_painted_head(ict, request.param, tmp)
    subject, truth = write_foreign_subject(tmp / "subject", head, request.param, LOOK)
    files = {v: next((subject / "photos").glob(f"{v}.*")) for v in ("front", "side")}
    return {v: iio.imread(p) for v, p in files.items()}, files, truth


def test_the_board_calibrates_another_renderers_cameras(photographed):
    from fitting.photo.cameras import calibrate_pair
    from fitting.photo.lens import undistorted_photos

    imgs, _, truth = photographed
    imgs, cams_json, _ = undistorted_photos(imgs, None, BOARD)
    boards = calibrate_pair(imgs, BOARD, cams_json, None)
    for v, b in boards.items():
        assert b.summary()["reprojection_rms_px"] < MAX_RMS_PX
        assert abs(b.camera.K[0, 0] / truth["cameras"][v]["K"][0, 0] - 1) < MAX_FOCAL_ERROR


def test_a_fit_is_refused_with_one_line_or_right_within_2_mm(photographed):
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head

    imgs, files, truth = photographed
    scene, fps = load_generic_head()
    try:
        res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], BOARD, None, texture=False,
                                    paths=(files["front"].name, files["side"].name))
    except InputError as e:
        text = str(e)
        assert "\n" not in text and (text.startswith(files["front"].name) or text.startswith(files["side"].name))
        return
    assert foreign_errors(res, truth)["face_fit_to_truth_mm_median"] <= 2.0
    assert np.isfinite(res.metrics["board_reprojection_rms_px"])
