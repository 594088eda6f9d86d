"""Photos resampled finer, for the photo fit's last try at a grid it refused.

A camera's thin painted lines (1.3-1.8 mm, 3.5-5 px at 2.7 px a millimetre), through a
Bayer mosaic, sharpening and JPEG's half-resolution colour, cross in junctions that the
thinning places 3-5 px from their nodes where the nodes are 8-11 px apart
(docs/photo_study.md, "Where the labels are lost").  The same photos resampled 1.5 times
finer (bicubic) thin into cleaner crossings, and some of the second renderer's pairs
refused along both paints are then labelled right (docs/photo_study.md, "Photos resampled
finer").  The fit's tolerances stay in pixels of the resampled photo but one:
the distance at which a fitted line counts as off the paint (evidence.OFF_PAINT_PX), which
is about the paint's own width and sharpness, so it is kept in the original photo's pixels.

The result is handed back in the original photo's pixels (cameras, junctions, paint masks);
the metrics' pixel figures are the resampled photos' (``metrics['photo_upscale']`` says by
how much).
"""

from __future__ import annotations

import copy

import numpy as np

from fitting.photo.cameras import cameras_data
from headmodel.camera import Camera

__all__ = ["UPSCALE", "upscaled_photos", "pixel_map", "camera_downscaled", "points_downscaled", "mask_downscaled"]

UPSCALE = 1.5
"""How much finer the last try resamples the photos (docs/photo_study.md, "Photos resampled
finer": at 1.5 two of the second renderer's ten pairs refused along both paints fit, 0.56
and 0.66 mm median, and the synthetic seed refused as wrong stays refused)."""


def pixel_map(s: float) -> np.ndarray:
    """(3, 3) the map of pixel coordinates (x, y, 1) of a photo to those of it resampled by s
    (pixel centres: x' + 0.5 = s (x + 0.5), as cv2.resize places them)."""
    return np.array([[s, 0.0, (s - 1.0) / 2.0], [0.0, s, (s - 1.0) / 2.0], [0.0, 0.0, 1.0]])


def upscaled_photos(images: dict, cameras_json, s: float) -> tuple[dict, object]:
    """(images {view: (H', W', 3) uint8} resampled by s, cameras_json with each stated K and
    image size moved to the resampled pixels (None stays None))."""
    import cv2

    out = {v: cv2.resize(np.ascontiguousarray(img), None, fx=s, fy=s, interpolation=cv2.INTER_CUBIC)
           for v, img in images.items()}
    if cameras_json is None:
        return out, None
    data = copy.deepcopy(cameras_data(cameras_json))
    S = pixel_map(s)
    for v, c in data.get("cameras", {}).items():
        if isinstance(c, dict) and "K" in c:
            c["K"] = (S @ np.asarray(c["K"], np.float64)).tolist()
        if isinstance(c, dict) and v in out and "width" in c and "height" in c:
            # the size the camera was calibrated for is the resampled photo's now
            c["width"], c["height"] = int(out[v].shape[1]), int(out[v].shape[0])
    return out, data


def camera_downscaled(cam: Camera, s: float, size: tuple[int, int]) -> Camera:
    """The Camera of a photo resampled by s back in the photo's own pixels (size (w, h))."""
    return Camera(np.linalg.inv(pixel_map(s)) @ cam.K, cam.R, cam.t, size[0], size[1], cam.near, cam.far)


def points_downscaled(uv: np.ndarray, s: float) -> np.ndarray:
    """(N, 2) pixels of a photo resampled by s back in the photo's own pixels."""
    return (np.asarray(uv, np.float64) - (s - 1.0) / 2.0) / s


def mask_downscaled(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: a mask of the resampled photo on the photo's own pixels (nearest)."""
    import cv2

    return cv2.resize(np.asarray(mask, np.uint8), (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST) > 0
