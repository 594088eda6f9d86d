"""Baking colours onto the Face's texture layout.

A scan gives a colour per fitted skin vertex (sampled from the nearest scan points); the
model wants an image in MakeHuman's UV layout.  The UV triangles are rasterized in texture
space with the corner colours interpolated, and texels no triangle covers (seams, the gaps
between UV islands) are filled from their neighbours so bilinear lookups at island borders
do not bleed background into the skin.
"""

from __future__ import annotations

import numpy as np

from fitting.photo.texture import texel_surface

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

    col = np.asarray(corner_colors, dtype=np.float64)
    tri, bary = texel_surface(np.asarray(tex_points, dtype=np.float64), np.asarray(tex_tris, dtype=np.int64), size)
    covered = tri >= 0
    img = np.zeros((size, size, 3), dtype=np.uint8)
    rgb = np.einsum("nk,nkc->nc", bary[covered], col[tri[covered]])
    img[covered] = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
    if fallback is not None:
        img[~covered] = np.asarray(fallback, dtype=np.uint8)[~covered]
    return img, covered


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
