"""Lens distortion removed before the photo fit: stated in cameras.json, or found from the
board when it shows."""

import json

import cv2
import numpy as np
import pytest

from fitting.photo.lens import undistorted_photos
from helpers.photo_truth import fit_synthetic_photos, shape_errors
from synth.lens import distorted


def _K(w=400, h=300, f=320.0):
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def _dots(K, k1):
    """A pinhole picture of dots, the same through the lens (synth.lens.distorted), the dots'
    pinhole positions and where OpenCV's distortion model puts them."""
    img = np.zeros((300, 400, 3), np.float32)
    pts = np.array([[x, y] for x in range(60, 341, 70) for y in range(50, 251, 50)], float)
    for x, y in pts:
        cv2.circle(img, (int(x), int(y)), 4, (1, 1, 1), -1, cv2.LINE_AA)
    img = cv2.GaussianBlur(img, (0, 0), 1.0)
    xn = np.c_[(pts[:, 0] - K[0, 2]) / K[0, 0], (pts[:, 1] - K[1, 2]) / K[1, 1], np.ones(len(pts))]
    seen, _ = cv2.projectPoints(xn, np.zeros(3), np.zeros(3), K, np.array([k1, 0, 0, 0, 0.0]))
    return img, distorted(img, K, k1), pts, seen.reshape(-1, 2)


def _centroid(img, p, r=9):
    x0, y0 = int(round(p[0])), int(round(p[1]))
    w = img[y0 - r:y0 + r + 1, x0 - r:x0 + r + 1, 0]
    yy, xx = np.mgrid[y0 - r:y0 + r + 1, x0 - r:x0 + r + 1]
    return np.array([(w * xx).sum(), (w * yy).sum()]) / w.sum()


@pytest.mark.parametrize("k1", [-0.2, -0.05, 0.1])
def test_the_synthetic_lens_bends_as_opencv_models_it(k1):
    """Dots moved by up to 2-8 px land where cv2.projectPoints puts them: measured 0.012-0.033
    px off for these k1 (bound 0.1); cv2.undistort takes them back."""
    K = _K()
    img, bent, pts, seen = _dots(K, k1)
    assert np.abs(seen - pts).max() > 1.5
    off = [np.linalg.norm(_centroid(bent, s) - s) for s in seen]
    assert max(off) < 0.1, off
    back = cv2.undistort(bent, K, np.array([k1, 0, 0, 0, 0.0]), None, K)
    assert max(np.linalg.norm(_centroid(back, p) - p) for p in pts) < 0.1


def test_stated_distortion_is_removed_and_zeroed_without_touching_the_input():
    img = (_dots(_K(), 0.0)[0] * 255).astype(np.uint8)
    K = _K()
    cams = {"cameras": {"front": {"K": K.tolist(), "dist": [-0.2, 0, 0, 0, 0]},
                        "side": {"K": K.tolist(), "dist": [0, 0, 0, 0, 0]}}}
    before = json.dumps(cams)
    out, cams2, removed = undistorted_photos({"front": img, "side": img}, cams)
    assert json.dumps(cams) == before
    assert cams2["cameras"]["front"]["dist"] == [0.0] * 5
    assert removed == {"front": {"dist": [-0.2, 0, 0, 0, 0], "from": "cameras.json"}}
    assert out["side"] is img and not np.array_equal(out["front"], img)
    same, cams3, none = undistorted_photos({"front": img}, {"cameras": {"front": {"K": K.tolist()}}})
    assert none == {} and same["front"] is img


def test_a_wide_lens_without_cameras_json_is_found_from_the_board(tmp_path):
    """Seed 1 through a 24 mm lens (53 deg) with k1 = -0.2, fitted with no cameras.json: with
    k1 held at 0 the board's focal length is off and the face ends 1.78 mm (median) / 4.53 mm
    (p95) from the truth, accepted; with k1 from the board 0.34 / 1.44 (seed 2: 2.20 / 6.80 ->
    0.46 / 1.83).  The board's k1 over six such views: within 0.012 of the truth, its
    deviation 0.005-0.008 (docs/photo_study.md, "Lens distortion"); bounds with a margin."""
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(
        tmp_path, 1, lens_k1=-0.2, fov_deg=(53.0, 53.0), cameras=False)
    removed = res.metrics["lens_distortion_removed"]
    assert set(removed) == {"front", "side"}, removed
    for v, d in removed.items():
        assert d["from"] == "board" and abs(d["dist"][0] + 0.2) < 0.03, removed
    e = shape_errors(res, truth, subject / "truth")
    assert e["face_fit_to_truth_mm_median"] <= 1.0 and e["face_fit_to_truth_mm_p95"] <= 3.5, e
