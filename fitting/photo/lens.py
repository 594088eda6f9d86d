"""Lens distortion: photos made pinhole before anything looks at them.

Every later step of the photo fit (the board's pose, the grid's and the outline's
projections, the texture) uses ``headmodel.camera.Camera``, a pinhole.  A lens bends
straight lines a few pixels near the frame's corners (barrel at 24-35 mm, slight pincushion
at 85 mm), as much as the grid's labelling can tolerate; so each photo whose distortion is
known is resampled once into the pinhole picture of the same K, and the cameras are
pinholes from then on.  The distortion is known

- from ``cameras.json``'s OpenCV ``dist`` (the user's own calibration), or else
- from the board: one view of a plane fixes the radial k1 only where the board reaches far
  enough from the image centre for it to show; its standard deviation from the calibration
  (``cv2.calibrateCameraExtended``) says whether it does, and k1 is taken only when it
  stands over K1_SIGNIFICANT deviations from 0 (on the synthetic photos: k1 -0.2 through a
  24 mm lens found within 0.012, deviation 0.005-0.008; a 56 mm lens's -0.05 or 0 has a
  deviation of 0.02-0.034, not significant, and there it moves the face by under 2 px).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from fitting.photo.cameras import MIN_CORNERS, cameras_data, detect_board, read_intrinsics

__all__ = ["undistorted_photos", "board_distortion", "K1_SIGNIFICANT"]

K1_SIGNIFICANT = 3.0
"""Standard deviations by which a board-estimated k1 must stand out from 0 to be used."""


def board_distortion(image: np.ndarray, board):
    """(K (3, 3), dist (5,)) of the photo (H, W, 3) uint8 from its ChArUco ``board`` with the
    radial k1 free (principal point at the centre, square pixels), or None when the board
    is too small to detect or k1 is not significant (K1_SIGNIFICANT)."""
    import cv2

    view = detect_board(image, board)
    if len(view.ids) < MIN_CORNERS:
        return None                      # calibrate_pair names the photo and what it found
    h, w = image.shape[:2]
    f0 = 1.2 * max(w, h)
    K0 = np.array([[f0, 0, (w - 1) / 2], [0, f0, (h - 1) / 2], [0, 0, 1.0]])
    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_FIX_ASPECT_RATIO
             | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3)
    _, K, dist, _, _, sd, _, _ = cv2.calibrateCameraExtended(
        [view.obj.astype(np.float32)], [view.img.astype(np.float32)], (w, h), K0, np.zeros(5), flags=flags)
    k1, k1_sd = float(dist.ravel()[0]), float(sd.ravel()[4])
    if not np.isfinite(k1_sd) or abs(k1) <= K1_SIGNIFICANT * max(k1_sd, 1e-9):
        return None
    return K, np.array([k1, 0.0, 0.0, 0.0, 0.0])


def undistorted_photos(images: dict, cameras_json, board=None):
    """(images, cameras, removed) for photos {view: (H, W, 3) uint8}, a cameras.json (path,
    parsed dict or None) and the ChArUco board: the photos resampled without their lens
    distortion where the cameras.json states one, or, for a view it does not describe, where
    the board shows one (:func:`board_distortion`); the cameras.json as a dict with the
    stated distortions zeroed (or the input itself when it did not change); and {view:
    {"dist": list, "from": "cameras.json" | "board"}} for what was removed."""
    import cv2

    data = cameras_data(cameras_json) if cameras_json is not None else None     # read once
    where = None if cameras_json is None or isinstance(cameras_json, dict) else Path(cameras_json)
    intr = read_intrinsics(data, path=where) if data is not None else {}
    bent = {v: (K, d, "cameras.json") for v, (K, d) in intr.items() if v in images and np.any(d != 0)}
    if board is not None:
        for v in images:
            if v not in intr:
                found = board_distortion(images[v], board)
                if found is not None:
                    bent[v] = (*found, "board")
    if not bent:
        return images, cameras_json, {}
    out = dict(images)
    for v, (K, d, _) in bent.items():
        out[v] = cv2.undistort(np.ascontiguousarray(images[v]), K, d, None, K)
    stated = [v for v, b in bent.items() if b[2] == "cameras.json"]
    if stated:
        cameras_json = copy.deepcopy(data)
        for v in stated:
            cameras_json["cameras"][v]["dist"] = [0.0] * len(bent[v][1])
    return out, cameras_json, {v: {"dist": d.tolist(), "from": src} for v, (K, d, src) in bent.items()}
