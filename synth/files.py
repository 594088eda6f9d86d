"""The files a synthetic subject is written as: images (PNG or JPEG) and JSON, atomically; the
generator's version that every truth file records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_bytes, atomic_write_text

__all__ = ["GENERATOR_VERSION", "write_image", "write_json", "jsonable"]



GENERATOR_VERSION = 1


def write_image(path: Path, img: np.ndarray, fmt: str, quality: int) -> Path:
    """RGB (H, W, 3) uint8 -> ``path`` with suffix .png or .jpg (atomically).

    PNG uses zlib's Huffman-only strategy: noisy photos do not compress by matching anyway,
    and it is ten times faster than the default at about the same size.
    """
    import cv2

    path = path.with_suffix(".jpg" if fmt == "jpg" else ".png")
    params = ([cv2.IMWRITE_JPEG_QUALITY, int(quality)] if fmt == "jpg" else
              [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY])
    ok, buf = cv2.imencode(path.suffix, np.ascontiguousarray(img[:, :, ::-1]), params)
    if not ok:
        raise RuntimeError(f"could not encode {path.name}")
    atomic_write_bytes(path, buf.tobytes())
    return path


def write_json(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1, default=jsonable) + "\n")


def jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON: {type(o).__name__}")
