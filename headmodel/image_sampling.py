"""Bilinear image sampling at continuous pixel positions: one definition for the photo fit, the
scan fit, the synthetic scanner and the texture flow.

Pixel positions: x runs along the columns, y down the rows, pixel centres at integers ((0, 0)
is the centre of the top-left pixel).  VRML texture coordinates ((0, 0) the image's
bottom-left corner, (1, 1) its top-right, v up) become pixel positions with
:func:`texture_pixels`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sample_bilinear", "texture_pixels"]


def sample_bilinear(image: np.ndarray, x, y, *, outside: float | None = None) -> np.ndarray:
    """Bilinear samples of ``image`` at the pixel positions (x, y).

    image   : (H, W) or (H, W, C), any real dtype (only the four texels around each sample
              are converted, so big uint8 textures stay cheap)
    x, y    : (N,) column and row positions, pixel centres at integers
    outside : None clamps the positions to the image (its edge pixels extend outward; NaN
              positions are an error); a number is the value at positions off
              [0, W - 1] x [0, H - 1] and at NaN ones
    returns (N,) or (N, C) float64; exactly the pixel values at pixel centres
    """
    image = np.asarray(image)
    if image.ndim not in (2, 3) or image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f"image must be a non-empty (H, W) or (H, W, C) array, got shape {image.shape}")
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(f"x and y must be (N,) arrays of one length, got shapes {x.shape} and {y.shape}")
    if outside is None:
        if np.isnan(x).any() or np.isnan(y).any():
            raise ValueError("NaN pixel positions (clamping needs a position; pass outside= to allow them)")
        return _bilinear_clamped(image, x, y)
    H, W = image.shape[:2]
    inside = (x >= 0) & (x <= W - 1) & (y >= 0) & (y <= H - 1)
    v = _bilinear_clamped(image, np.where(inside, x, 0.0), np.where(inside, y, 0.0))
    return np.where(inside[:, None] if v.ndim == 2 else inside, v, float(outside))


def texture_pixels(uv, shape) -> tuple[np.ndarray, np.ndarray]:
    """(x (N,), y (N,)) pixel positions of texture coordinates uv (N, 2) ((0, 0) bottom-left,
    v up) in an image of ``shape`` (H, W, ...)."""
    uv = np.asarray(uv)
    h, w = shape[:2]
    return uv[:, 0] * w - 0.5, (1.0 - uv[:, 1]) * h - 0.5


def _bilinear_clamped(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    x = np.clip(x, 0, w - 1)
    y = np.clip(y, 0, h - 1)
    x0, y0 = x.astype(np.int64), y.astype(np.int64)        # floor, as both are >= 0 here
    fx, fy = x - x0, y - y0
    # one flat index per corner: gathering rows of a (H*W, C) view is much faster than
    # indexing (H, W, C) with two index arrays (the texture flow samples often)
    i00 = y0 * w + x0
    step_x = x0 < w - 1
    i01 = i00 + step_x
    i10 = i00 + np.where(y0 < h - 1, w, 0)
    i11 = i10 + step_x
    flat = image.reshape(h * w, *image.shape[2:])
    if image.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    # the evaluation order every former copy used, so their results stay bit-identical; the
    # texels promote to float64 in the products
    g = lambda i: np.take(flat, i, axis=0)  # noqa: E731  (take: several times faster than flat[i])
    gx = 1 - fx
    top = g(i00) * gx + g(i01) * fx
    bottom = g(i10) * gx + g(i11) * fx
    return top * (1 - fy) + bottom * fy
