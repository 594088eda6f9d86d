"""A photo whose camera model does not fit its own board is refused before the fit: the
head would come out at a wrong scale with a grid that still agrees with its paint."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from fitting.photo.cameras import BoardView, calibrate_pair
from fitting.photo.checks import MAX_BOARD_RMS_PX, check_board
from fitting.photo.fit_photos import fit_neutral_to_photos
from fitting.photo.lens import undistorted_photos
from headmodel.errors import InputError
from headmodel.generic import load_generic_head
from helpers.photo_truth import load_truth
from synth.photos import PhotoSettings
from synth.subject import SynthSettings, make_subject


def _view(rms_px: float, source: str) -> BoardView:
    e = np.full(40, rms_px)
    return BoardView(np.arange(40), np.zeros((40, 3)), np.zeros((40, 2)), 12, reprojection_px=e,
                     intrinsics_from=source)


def test_corners_on_the_model_pass_and_off_it_are_refused_naming_the_photo():
    check_board({"front": _view(0.2, "board"), "side": _view(MAX_BOARD_RMS_PX * 0.99, "cameras.json")},
                {"front": "front.jpg", "side": "side.jpg"})
    with pytest.raises(InputError) as e:
        check_board({"front": _view(0.2, "board"), "side": _view(0.8, "cameras.json")},
                    {"front": "front.jpg", "side": "side.jpg"})
    msg = str(e.value)
    assert "side.jpg" in msg and "0.80 px" in msg and "cameras.json is not this photo's" in msg
    with pytest.raises(InputError, match="state its distortion"):
        check_board({"front": _view(0.9, "board")}, None)


def test_a_wide_lens_stated_without_its_distortion_is_refused(tmp_path):
    """Seed 1 through a 24 mm lens (53 deg) with k1 = -0.2, its cameras.json saying no
    distortion: the board's corners sit 0.76-0.97 px off (20 such views, seeds 1-10; fitted
    anyway, the face ends 1.8-2.2 mm off, docs/photo_study.md "Camera model"); the same
    cameras.json with its k1 fits the board to 0.10-0.20 px and passes this check."""
    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",),
                      photos=PhotoSettings(lens_k1=-0.2, fov_deg=(53.0, 53.0)))
    subject, _ = make_subject(tmp_path, "wide", 1, s)
    truth = load_truth(subject)
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png")[..., :3] for v in ("front", "side")}
    stated = json.loads((subject / "photos" / "cameras.json").read_text())
    right, cams, _ = undistorted_photos(imgs, stated, truth["board"])
    check_board(calibrate_pair(right, truth["board"], cams), None)
    for c in stated["cameras"].values():
        c["dist"] = [0.0] * 5
    scene, fps = load_generic_head()
    with pytest.raises(InputError, match=r"front\.png.*off the camera model"):
        fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"], stated, texture=False,
                              paths=(subject / "photos" / "front.png", subject / "photos" / "side.png"))
