"""Baking colours onto the Face's texture layout.

A scan gives a colour per fitted skin vertex (sampled from the nearest scan points); the
model wants an image in MakeHuman's UV layout.  The UV triangles are rasterized in texture
space with the corner colours interpolated, and texels no triangle covers (seams, the gaps
between UV islands) are filled from their neighbours so bilinear lookups at island borders
do not bleed background into the skin.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bake_corner_colors", "fill_empty_texels"]


def bake_corner_colors(tex_points: np.ndarray, tex_tris: np.ndarray, corner_colors: np.ndarray,
                       size: int = 1024, fallback=None) -> tuple[np.ndarray, np.ndarray]:
    """Rasterize colours into a texture.

    tex_points    : (T, 2) float64 texture coordinates in [0, 1] (v up, as in VRML)
    tex_tris      : (F, 3) int64 indices into tex_points
    corner_colors : (F, 3, 3) float64 in [0, 1], the colour at each triangle corner
    size          : texture width and height in texels
    fallback      : (size, size, 3) uint8 image to keep where no triangle lands, or None
    returns       : image (size, size, 3) uint8 and covered (size, size) bool
    """
    uv = np.asarray(tex_points, dtype=np.float64)
    tris = np.asarray(tex_tris, dtype=np.int64)
    col = np.asarray(corner_colors, dtype=np.float64)
    # texel centres: x = u * size - 0.5, row = (1 - v) * size - 0.5
    P = np.stack([uv[:, 0] * size - 0.5, (1.0 - uv[:, 1]) * size - 0.5], axis=1)[tris]   # (F, 3, 2)
    acc = np.zeros((size * size, 3))
    hit = np.zeros(size * size, dtype=bool)
    lo = np.clip(np.floor(P.min(axis=1)), 0, size - 1).astype(np.int64)
    hi = np.clip(np.ceil(P.max(axis=1)), 0, size - 1).astype(np.int64)
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    for chunk in np.array_split(np.arange(len(tris)), max(1, int((nx * ny).sum() // 2_000_000) + 1)):
        _raster_chunk(P[chunk], col[chunk], lo[chunk], nx[chunk], ny[chunk], size, acc, hit)
    img = np.clip(acc.reshape(size, size, 3) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    covered = hit.reshape(size, size)
    if fallback is not None:
        img[~covered] = np.asarray(fallback, dtype=np.uint8)[~covered]
    return img, covered


def _raster_chunk(P, col, lo, nx, ny, size, acc, hit) -> None:
    """Every (triangle, bounding-box texel) pair at once; barycentric inside test."""
    n = nx * ny
    tri = np.repeat(np.arange(len(P)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    x = lo[tri, 0] + k % nx[tri]
    y = lo[tri, 1] + k // nx[tri]
    a, b, c = P[tri, 0], P[tri, 1], P[tri, 2]
    den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    ok = np.abs(den) > 1e-12
    den = np.where(ok, den, 1.0)
    w0 = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / den
    w1 = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / den
    w2 = 1.0 - w0 - w1
    eps = -1e-6
    inside = ok & (w0 >= eps) & (w1 >= eps) & (w2 >= eps)
    t, w = tri[inside], np.stack([w0, w1, w2], axis=1)[inside]
    pix = (y[inside] * size + x[inside]).astype(np.int64)
    acc[pix] = np.einsum("nk,nkc->nc", w, col[t])
    hit[pix] = True


def fill_empty_texels(image: np.ndarray, covered: np.ndarray, margin: int = 8) -> np.ndarray:
    """Grow covered colours ``margin`` texels into uncovered ones (OpenCV inpainting on a
    band around the islands), so texture filtering at UV seams stays on skin colour.

    image : (H, W, 3) uint8; covered : (H, W) bool; returns (H, W, 3) uint8
    """
    import cv2

    hole = (~covered).astype(np.uint8)
    band = cv2.dilate(covered.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=margin)
    mask = (hole & band).astype(np.uint8) * 255
    if not mask.any():
        return image.copy()
    return cv2.inpaint(np.ascontiguousarray(image), mask, 3, cv2.INPAINT_TELEA)
