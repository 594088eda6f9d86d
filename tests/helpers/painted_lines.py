"""Skin with painted lines, drawn exactly, and the JPEG a camera would make of it, for the
grid-detection tests."""

from __future__ import annotations

import numpy as np

SKIN, PAINT = np.array([215.0, 165.0, 135.0]), np.array([15.0, 20.0, 72.0])


def paint_lines(polylines, size, ss=4, width=2.5, blur=0.7, noise=2.0, seed=0, skin=SKIN, paint=PAINT):
    """(H, W, 3) uint8 ``skin`` with ``paint`` lines ``width`` px wide along polylines [(k, 2)
    px], rendered at ss x and area-averaged, so line centres are exact to the pixel-centre
    convention; size (W, H)."""
    import cv2

    W, H = size
    cov = np.zeros((H * ss, W * ss), np.uint8)
    for p in polylines:
        q = np.round((np.asarray(p) * ss + (ss - 1) / 2) * 16).astype(np.int32)
        cv2.polylines(cov, [q], False, 255, int(round(width * ss)), cv2.LINE_AA, 4)
    c = cv2.resize(cov.astype(np.float32) / 255, (W, H), interpolation=cv2.INTER_AREA)
    c = cv2.GaussianBlur(c, (0, 0), blur)
    rng = np.random.default_rng(seed)
    img = np.asarray(skin) * (1 - c[..., None]) + np.asarray(paint) * c[..., None] + rng.normal(0, noise, (H, W, 3))
    return np.clip(img, 0, 255).astype(np.uint8)


def jpeg_420(img: np.ndarray, quality: int = 90) -> np.ndarray:
    """``img`` (H, W, 3) uint8 RGB through a JPEG with 4:2:0 chroma (Pillow, as cameras write)."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="JPEG", quality=quality, subsampling=2)
    return np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("RGB"))
