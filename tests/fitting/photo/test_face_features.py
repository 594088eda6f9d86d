"""The face's own features in the front photo and the start pose from them
(fitting.photo.face_features, fit_steps.feature_start)."""

import imageio.v3 as iio
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fitting.photo import fit_steps
from fitting.photo.face_features import FEATURE_GROUPS, feature_miss, feature_pose, front_landmarks
from headmodel.camera import Camera
from headmodel.generic import load_generic_head, generic_feature_points


def _front_camera(distance_mm=1300.0):
    """A 50 mm lens on a 36 mm wide, 2400 px sensor, looking along the head's -z."""
    R = np.diag([1.0, -1.0, -1.0])
    return Camera([[3333.0, 0, 1200.0], [0, 3333.0, 800.0], [0, 0, 1]], R, -R @ np.array([0.0, 0.0, distance_mm]),
                  2400, 1600)


def _feature_points():
    scene, fps = load_generic_head()
    V = scene.world_points("Face")
    return {k: V[p.vertex] for k, p in fps.items() if p.node == "Face" and p.vertex is not None}


def _moved(M, axis, deg, shift):
    D = np.eye(4)
    D[:3, :3] = Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float)).as_matrix()
    D[:3, 3] = shift
    return D @ M


def test_the_feature_pose_undoes_a_roll_and_a_shift_across_the_view():
    cam, pts = _front_camera(), _feature_points()
    truth = np.eye(4)
    marks = {k: cam.project(p[None])[0][0] for k, p in pts.items()}
    M0 = _moved(truth, cam.R[2], 4.0, 6.0 * cam.R[0] - 4.0 * cam.R[1])
    M, residual = feature_pose(cam, M0, pts, marks)
    X = np.array([pts[k] for g in FEATURE_GROUPS for k in g])
    off0 = np.linalg.norm(X @ M0[:3, :3].T + M0[:3, 3] - X, axis=1).max()
    off = np.linalg.norm(X @ M[:3, :3].T + M[:3, 3] - X, axis=1).max()
    assert off0 > 5.0 and off < 0.05 and residual < 0.05


def test_the_feature_pose_keeps_the_start_s_depth_and_turn_out_of_the_view():
    cam, pts = _front_camera(), _feature_points()
    marks = {k: cam.project(p[None])[0][0] for k, p in pts.items()}
    M0 = _moved(np.eye(4), [0.0, 0.0, 0.0], 0.0, 20.0 * cam.R[2])      # 20 mm nearer the camera
    M, _ = feature_pose(cam, M0, pts, marks)
    # the front photo cannot tell depth from size: the fit moves the head across the view only
    assert abs(np.dot(M[:3, 3] - M0[:3, 3], cam.R[2])) < 1e-9


def test_no_feature_pose_without_every_feature():
    cam, pts = _front_camera(), _feature_points()
    marks = {k: cam.project(p[None])[0][0] for k, p in pts.items() if k != "9.3"}
    assert feature_pose(cam, np.eye(4), pts, marks) is None


def test_a_photo_without_a_face_has_no_landmarks():
    img = np.random.default_rng(0).integers(90, 110, (600, 800, 3)).astype(np.uint8)
    assert front_landmarks(img, np.zeros(img.shape[:2], bool), (200, 100, 600, 500)) is None


@pytest.fixture(scope="module")
def synthetic_front(tmp_path_factory):
    """(front photo, its grid detection, true front camera, true world Face) of synthetic person 1."""
    from fitting.photo.grid_detect import detect_grid
    from helpers.photo_truth import photo_subject

    path, truth = photo_subject(tmp_path_factory.mktemp("synth"), 1)
    img = iio.imread(path / "photos" / "front.png")[..., :3]
    return img, detect_grid(img), truth["cams"]["front"], truth["scene"].world_points("Face")


def test_landmarks_on_a_painted_synthetic_face_lie_on_its_true_features(synthetic_front):
    img, det, cam, W = synthetic_front
    fps = generic_feature_points()
    uv = cam.project(W)[0]
    marks = front_landmarks(img, det.mask, (*uv.min(axis=0), *uv.max(axis=0)))
    assert marks is not None
    at = {k: cam.project(W[[fps[k].vertex]])[0][0] for k in marks}
    span = np.linalg.norm(at["3.12"] - at["3.7"])
    for group in FEATURE_GROUPS:
        miss = np.linalg.norm(np.mean([marks[k] for k in group], axis=0) - np.mean([at[k] for k in group], axis=0))
        # synthetic persons 1-8 (docs/photo_study.md, "The face's own features"): 0.6-4.5 % of the
        # eye span; a face found elsewhere (a cheek, the board) is off by the span itself
        assert miss < 0.07 * span, (group, miss, span)


def test_without_mediapipe_there_are_no_landmarks_and_no_feature_start(monkeypatch, synthetic_front):
    img, det, cam, W = synthetic_front

    def missing(*a, **k):
        raise ImportError("No module named 'mediapipe'")

    monkeypatch.setattr(fit_steps, "front_landmarks", missing)
    marks, info = fit_steps.face_landmarks(img, det, cam, np.eye(4), W, {})
    assert marks is None and "mediapipe" in info["unavailable"]
    assert fit_steps.feature_start(cam, np.eye(4), _feature_points(), marks, info)() is None


def test_a_fit_s_features_are_measured_against_the_landmarks():
    cam, pts = _front_camera(), _feature_points()
    marks = {k: cam.project(p[None])[0][0] for k, p in pts.items()}
    assert feature_miss(cam, pts, marks)["largest_share"] < 1e-6
    shifted = {k: p + np.array([0.0, 10.0, 0.0]) for k, p in pts.items()}      # a row (10 mm) up
    out = feature_miss(cam, shifted, marks)
    # 10 mm on a 1.3 m, 50 mm camera: ~26 px, against an eye span of ~90 mm, ~230 px
    assert 0.08 < out["largest_share"] < 0.15 and min(out["miss_px"].values()) > 20
