"""Photos checked against the image size their cameras were calibrated for.

K in cameras.json is in pixels of a photo of one size: a photo resized since (a 10 x 10 px
thumbnail, a phone's downscaled copy) makes every projection wrong, and was reported as a
missing ChArUco board.  The size is compared first, naming the photo and both sizes.
"""

from __future__ import annotations

import json
from pathlib import Path

from headmodel.errors import InputError

__all__ = ["calibrated_sizes", "check_photo_size"]


def calibrated_sizes(cameras_json) -> dict[str, tuple[int, int]]:
    """{view: (width, height) px} of the cameras in cameras.json (a path or its parsed dict)
    that state their image size; views without one are left out."""
    data = cameras_json
    if not isinstance(cameras_json, dict):
        try:
            data = json.loads(Path(cameras_json).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return {}                      # read_intrinsics names the unreadable file
    cams = data.get("cameras") if isinstance(data, dict) else None
    out = {}
    for view, c in (cams or {}).items():
        w, h = (c.get("width"), c.get("height")) if isinstance(c, dict) else (None, None)
        if isinstance(w, int) and isinstance(h, int) and not isinstance(w, bool) and w > 0 and h > 0:
            out[view] = (w, h)
    return out


def check_photo_size(view: str, shape: tuple, name, cameras_json, sizes: dict | None = None) -> None:
    """InputError naming photo ``name`` when its (H, W, ...) ``shape`` is not the size the
    cameras.json camera of ``view`` was calibrated for."""
    sizes = calibrated_sizes(cameras_json) if sizes is None else sizes
    want = sizes.get(view)
    have = (int(shape[1]), int(shape[0]))
    if want is not None and have != want:
        where = f" ({cameras_json})" if not isinstance(cameras_json, dict) else ""
        raise InputError(f"the photo is {have[0]} x {have[1]} px, but cameras.json{where} calibrated the {view} "
                         f"camera for {want[0]} x {want[1]} px (resized, or another camera's photo)", path=name)
