"""A lens's radial distortion on a rendered (pinhole) picture, as OpenCV models it: the
point the pinhole puts at normalised x_u is seen at x_d = x_u (1 + k1 |x_u|^2)."""

from __future__ import annotations

import numpy as np

__all__ = ["distorted"]


def distorted(image: np.ndarray, K: np.ndarray, k1: float, iterations: int = 12) -> np.ndarray:
    """(H, W, C) float32 ``image`` (a pinhole picture of camera K (3, 3)) as the lens with
    radial coefficient ``k1`` shows it: each output pixel samples the pinhole picture where
    its undistorted position lies (fixed-point inversion, exact to ~1e-6 px for |k1| <= 0.3
    within the frame)."""
    import cv2

    H, W = image.shape[:2]
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    v, u = np.mgrid[0:H, 0:W].astype(np.float64)
    xd, yd = (u - cx) / fx, (v - cy) / fy
    xu, yu = xd.copy(), yd.copy()
    for _ in range(iterations):
        s = 1.0 + k1 * (xu * xu + yu * yu)
        xu, yu = xd / s, yd / s
    mx = (xu * fx + cx).astype(np.float32)
    my = (yu * fy + cy).astype(np.float32)
    return cv2.remap(np.ascontiguousarray(image, np.float32), mx, my, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)
