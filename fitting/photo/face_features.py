"""The face's own features in the front photo (eye corners, mouth corners, nose), and a start
pose of the generic head from them.

The painted grid is periodic: a start a row or a column off labels the grid a row or a
column off, and the grid alone cannot tell (docs/photo_study.md, "Another renderer").  The
eyes, the nose and the mouth are not periodic.  They are found by MediaPipe's face mesh
(its landmark model ships inside the wheel) on the front photo with the paint inpainted
away: a face under a dense dark grid is no face to the detector, the same face without it
is (the second renderer's seed 17: none found with the paint, all 478 landmarks without).
The generic head's feature points at those landmarks (MPEG-4 3.7/3.8/3.11/3.12, 8.3/8.4,
9.3) then give the head's roll and its place across the front camera's view; its size, its
depth and its pitch and yaw stay the grid start's.

    front_landmarks(image, paint, box)          ->  {fp label: (2,) px} or None
    feature_pose(cam, M0, points, landmarks)    ->  ((4, 4), residual px) or None
    feature_miss(cam, points, landmarks)        ->  how far a fit's features lie from them
"""

from __future__ import annotations

import os
import sys
import warnings
from contextlib import contextmanager

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from fitting.photo.texture import remove_paint

__all__ = ["front_landmarks", "feature_pose", "feature_miss", "LANDMARK_OF_FP", "FEATURE_GROUPS"]

LANDMARK_OF_FP = {
    "3.12": 33, "3.8": 133, "3.11": 362, "3.7": 263,      # eye corners: right outer, inner; left inner, outer
    "8.4": 61, "8.3": 291, "9.3": 1,                       # mouth corners, nose tip
}
"""MPEG-4 feature point -> MediaPipe face-mesh landmark at the same place (the subject's
left and right, as both name them)."""

FEATURE_GROUPS = (("3.12", "3.8"), ("3.11", "3.7"), ("8.4", "8.3"), ("9.3",))
"""The features a start is fitted to, each the mean of its points: the right eye, the left
eye, the mouth, the nose tip."""

_CROP_SIDE_PX = 512
_BOX_MARGIN = 0.25


@contextmanager
def _quiet_stderr():
    """File descriptor 2 sent to /dev/null: MediaPipe's C++ side (absl, TensorFlow Lite) writes
    its start-up notices there, before and beyond any logging setting Python can reach, and a
    command's user should see the fit's own lines only."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def front_landmarks(image: np.ndarray, paint: np.ndarray, box) -> dict | None:
    """{MPEG-4 feature point label: (2,) float64 px} found in the front photo, or None when
    the face mesh finds no face.

    image : (H, W, 3) uint8 RGB photo
    paint : (H, W) bool the detected paint, inpainted away first
    box   : (x0, y0, x1, y1) px where the head is (grown by a quarter each side)
    """
    import cv2

    from mediapipe.python.solutions import face_mesh

    img = np.asarray(image)
    H, W = img.shape[:2]
    x0, y0, x1, y1 = (float(b) for b in box)
    mx, my = _BOX_MARGIN * (x1 - x0), _BOX_MARGIN * (y1 - y0)
    x0, y0 = int(max(0, x0 - mx)), int(max(0, y0 - my))
    x1, y1 = int(min(W, x1 + mx)), int(min(H, y1 + my))
    if x1 - x0 < 16 or y1 - y0 < 16:
        return None
    crop = remove_paint(img[y0:y1, x0:x1], np.asarray(paint, bool)[y0:y1, x0:x1])
    scale = _CROP_SIDE_PX / max(x1 - x0, y1 - y0)
    crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    with warnings.catch_warnings(), _quiet_stderr():
        # protobuf 4's notice about an API MediaPipe 0.10 still calls
        warnings.simplefilter("ignore", UserWarning)
        with face_mesh.FaceMesh(static_image_mode=True, max_num_faces=1, refine_landmarks=False,
                                min_detection_confidence=0.3) as mesh:
            found = mesh.process(np.ascontiguousarray(crop))
    if not found.multi_face_landmarks:
        return None
    h, w = crop.shape[:2]
    marks = found.multi_face_landmarks[0].landmark
    return {fp: np.array([x0 + marks[i].x * w / scale, y0 + marks[i].y * h / scale])
            for fp, i in LANDMARK_OF_FP.items()}


_LABELS = [k for g in FEATURE_GROUPS for k in g]
_GROUP = np.repeat(np.arange(len(FEATURE_GROUPS)), [len(g) for g in FEATURE_GROUPS])


def _centres(uv: np.ndarray) -> np.ndarray:
    """(G, 2): the mean of each of FEATURE_GROUPS's rows of uv (len(_LABELS), 2), in _LABELS order."""
    out = np.zeros((len(FEATURE_GROUPS), 2))
    np.add.at(out, _GROUP, uv)
    return out / np.bincount(_GROUP)[:, None]


def _both_have(points: dict, landmarks: dict) -> bool:
    return all(k in points and k in landmarks for k in _LABELS)


def feature_pose(cam, M0: np.ndarray, points: dict, landmarks: dict):
    """((4, 4) pose, median residual px) or None: the start pose M0 (4, 4) generic head ->
    board frame turned about the front camera ``cam``'s axis and moved across its view so
    the generic head's features (points {label: (3,) model mm}) project onto the landmarks
    ({label: (2,) px}).  Only what every face shares is fitted: the eyes' and the mouth's
    centres (means of their corners) and the nose tip, since a person's mouth is wider or
    lips fuller than the generic head's, which would turn a fit of the corners themselves
    (the second renderer's seed 17: corners 12 px in, lower lip 20 px up, and a fit of all
    the points turned the head 10 degrees).  M0's size, pitch, yaw and depth are kept.
    None when a feature is missing."""
    if not _both_have(points, landmarks):
        return None
    X = np.array([points[k] for k in _LABELS], dtype=np.float64) @ M0[:3, :3].T + M0[:3, 3]
    uv = _centres(np.array([landmarks[k] for k in _LABELS], dtype=np.float64))
    c = X.mean(axis=0)
    axis, across = cam.R[2], cam.R[:2]      # the camera's axis and image axes in the board frame

    def moved(p):
        return (X - c) @ Rotation.from_rotvec(p[0] * axis).as_matrix().T + c + p[1:] @ across

    def residual(p):
        # each feature where its points' projections meet on average, as the landmarks are averaged
        return (_centres(cam.project(moved(p))[0]) - uv).ravel()

    fit = least_squares(residual, np.zeros(3))
    R = Rotation.from_rotvec(fit.x[0] * axis).as_matrix()
    D = np.eye(4)
    D[:3, :3], D[:3, 3] = R, c - R @ c + fit.x[1:] @ across
    err = np.linalg.norm(residual(fit.x).reshape(-1, 2), axis=1)
    return D @ M0, float(np.median(err))


def feature_miss(cam, points: dict, landmarks: dict) -> dict | None:
    """How far a fit's features (points {FP label: (3,) board-frame mm}) project from the
    front photo's landmarks ({label: (2,) px}) in cam: each of FEATURE_GROUPS's means, px,
    and the largest as a share of the landmarks' eye span (outer corner to outer corner),
    which does not depend on the photo's scale.  None when a feature is missing."""
    if not _both_have(points, landmarks):
        return None
    d = np.linalg.norm(_centres(cam.project(np.array([points[k] for k in _LABELS]))[0])
                       - _centres(np.array([landmarks[k] for k in _LABELS])), axis=1)
    span = float(np.linalg.norm(landmarks["3.12"] - landmarks["3.7"]))
    return {"miss_px": {"+".join(g): round(float(v), 2) for g, v in zip(FEATURE_GROUPS, d)},
            "eye_span_px": round(span, 1), "largest_share": round(float(d.max()) / max(span, 1e-9), 4)}
