"""Orthographic grey and depth renders of coloured points, for the texture-flow step
(:mod:`adt_synthesis.texture_flow`): views framing a face, a splatted render with its gaps
filled, sampling and the texture's local strength.  Plain functions on arrays, in the
model's frame.

    framed_views(Y, region, yaws, pixel_mm, normals, min_facing)  ->  [View]
    render(view, X, gray, depth_tol_mm)                           ->  grey, depth, valid (H, W)
    near_mask(view, X)                                            ->  (H, W) uint8 round X's pixels
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from headmodel.image_sampling import sample_bilinear

__all__ = ["View", "framed_views", "render", "bilinear", "to_uint8", "texture_strength", "near_mask"]


@dataclass(frozen=True)
class View:
    u: np.ndarray            # (3,) image right
    v: np.ndarray            # (3,) image up
    d: np.ndarray            # (3,) viewing direction (into the scene)
    origin: np.ndarray       # (3,) the model point at pixel (0, 0), depth 0
    pixel_mm: float
    shape: tuple[int, int]   # (rows, columns)

    def project(self, X: np.ndarray):
        """(cols (S,), rows (S,), depth (S,) mm, larger nearer) of points X (S, 3)."""
        R = X - self.origin
        return R @ self.u / self.pixel_mm, -(R @ self.v) / self.pixel_mm, -(R @ self.d)

    def lift(self, cols, rows, depth) -> np.ndarray:
        """(S, 3) model points at image positions and depths (the inverse of project)."""
        return (self.origin + np.outer(cols * self.pixel_mm, self.u) - np.outer(rows * self.pixel_mm, self.v)
                - np.outer(depth, self.d))


def framed_views(Y: np.ndarray, region: np.ndarray, yaws_deg, pixel_mm: float, normals: np.ndarray, min_facing: float,
           margin_mm: float = 8.0):
    """One :class:`View` per yaw, framing the region's vertices of Y (n, 3) that face it
    (normals (n, 3) within ``min_facing``): a side view holds its own half of the face."""
    out = []
    for yaw in yaws_deg:
        a = np.radians(yaw)
        d = np.array([-np.sin(a), 0.0, -np.cos(a)])      # the face looks along +z
        u = np.array([np.cos(a), 0.0, -np.sin(a)])
        v = np.array([0.0, 1.0, 0.0])
        facing = region & (normals @ -d >= min_facing)
        X = Y[facing if facing.sum() >= 3 else region]
        lo = np.array([(X @ u).min(), (X @ v).min()]) - margin_mm
        hi = np.array([(X @ u).max(), (X @ v).max()]) + margin_mm
        depth0 = (X @ -d).max() + margin_mm
        origin = lo[0] * u + hi[1] * v - depth0 * -d
        shape = (int(np.ceil((hi[1] - lo[1]) / pixel_mm)) + 1, int(np.ceil((hi[0] - lo[0]) / pixel_mm)) + 1)
        out.append(View(u, v, d, origin, pixel_mm, shape))
    return out


def render(view: View, X: np.ndarray, gray: np.ndarray, depth_tol_mm: float):
    """(grey (H, W), depth (H, W) mm, valid (H, W) bool) of points X (S, 3) with grey (S,):
    the front surface per pixel (points within ``depth_tol_mm`` of the nearest in a 3x3
    neighbourhood), averaged and filled across the gaps between points by normalised
    convolution."""
    H, W = view.shape
    c, r, z = view.project(X)
    ci, ri = np.rint(c).astype(np.int64), np.rint(r).astype(np.int64)
    inside = (ci >= 0) & (ci < W) & (ri >= 0) & (ri < H)
    pix, z, g = (ri * W + ci)[inside], z[inside], gray[inside]
    near = np.full(H * W, -1e9, np.float32)
    np.maximum.at(near, pix, z.astype(np.float32))       # the nearest point per pixel
    near = cv2.dilate(near.reshape(H, W), np.ones((3, 3), np.uint8)).ravel()
    front = z >= near[pix] - depth_tol_mm
    pix, z, g = pix[front], z[front], g[front]
    sums = [np.bincount(pix, weights=w, minlength=H * W).reshape(H, W).astype(np.float32)
            for w in (None, g, z)]
    blurred = [cv2.GaussianBlur(x, (0, 0), 1.0) for x in sums]
    valid = blurred[0] > 0.05
    weight = np.where(valid, blurred[0], 1.0)
    return blurred[1] / weight, blurred[2] / weight, valid


def bilinear(img: np.ndarray, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """img (H, W[, k]) sampled at (S,) positions (clamped to the image)."""
    H, W = img.shape[:2]
    # clamped 0.001 px short of the last row and column, as this step always sampled
    return sample_bilinear(img, np.clip(cols, 0, W - 1.001), np.clip(rows, 0, H - 1.001))


def to_uint8(a: np.ndarray, b: np.ndarray, valid: np.ndarray):
    """Both grey images (H, W) on one 8-bit scale: a's 1st-99th percentile over ``valid``."""
    lo, hi = np.percentile(a[valid], [1, 99]) if valid.any() else (0.0, 1.0)
    scale = 255.0 / max(hi - lo, 1e-6)
    return [np.clip((img - lo) * scale, 0, 255).astype(np.uint8) for img in (a, b)]


def texture_strength(img: np.ndarray) -> np.ndarray:
    """(H, W) the square root of the structure tensor's smaller eigenvalue over 5x5 pixels:
    how well a patch's position is fixed by its texture (grey levels per pixel)."""
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    a, b, c = (cv2.boxFilter(x, -1, (5, 5)) for x in (gx * gx, gx * gy, gy * gy))
    lam = 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + b * b)
    return np.sqrt(np.maximum(lam, 0.0))


def near_mask(view: View, X: np.ndarray) -> np.ndarray:
    """(H, W) uint8: 1 at and round (9x9 pixels) the pixels of points X (S, 3)."""
    H, W = view.shape
    c, r, _ = view.project(X)
    ci, ri = np.rint(c).astype(np.int64), np.rint(r).astype(np.int64)
    ok = (ci >= 0) & (ci < W) & (ri >= 0) & (ri < H)
    m = np.zeros((H, W), np.uint8)
    m[ri[ok], ci[ok]] = 1
    return cv2.dilate(m, np.ones((9, 9), np.uint8))
