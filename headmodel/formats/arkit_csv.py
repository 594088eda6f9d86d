"""Live Link Face CSV takes (ARKit blend shape weights per frame) as FAP streams.

Epic's Live Link Face app records a take as CSV: a header ``Timecode, BlendShapeCount,
EyeBlinkLeft, ..., TongueOut, HeadYaw, HeadPitch, HeadRoll, LeftEyeYaw, ...`` and one row per
frame, weights 0..1, timecodes ``HH:MM:SS:FF.fff``.  Column names match ARKit's
(:data:`headmodel.arkit.ARKIT_NAMES`) case-insensitively and in any order; all 52 are
required, the head columns optional (radians, taken as MPEG-4's head_yaw / head_pitch /
head_roll: + is the face's own left, down, right; one AU = 1e-5 rad).  The eye-rotation
columns are ignored: the eyeLook* shapes already turn the eyes.

The frame rate is not in the file: ``fps`` when given, else the timecodes' frame field
(its largest value + 1, snapped to 24, 25, 30, 48, 50 or 60), else 60, the app's default.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.arkit import ARKIT_NAMES, arkit_to_faps
from headmodel.errors import InputError
from headmodel.formats.fap import FAPStream

__all__ = ["ArkitTake", "read", "parse", "take_stream", "HEAD_COLUMNS"]

HEAD_COLUMNS = {"headyaw": 49, "headpitch": 48, "headroll": 50}
_RATES = (24, 25, 30, 48, 50, 60)
_TIMECODE = re.compile(r"^\d+:\d+:\d+:(\d+)(?:\.\d+)?$")


@dataclass(frozen=True)
class ArkitTake:
    """weights : (N, 52) float64 in ARKIT_NAMES order; head : (N, 3) float64 yaw, pitch, roll
    in radians (zeros when the take has none); fps : frames per second."""

    weights: np.ndarray
    head: np.ndarray
    fps: float
    name: str = "arkit"


def read(path, *, fps: float | None = None) -> ArkitTake:
    """A Live Link Face CSV file; InputError naming the file (and line) otherwise."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror or e}", path=path) from None
    except UnicodeDecodeError as e:
        raise InputError(f"not UTF-8 text (byte {e.start})", path=path) from None
    return parse(text, path=path, fps=fps, name=path.stem)


def parse(text: str, *, path=None, fps: float | None = None, name: str = "arkit") -> ArkitTake:
    rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    if not rows:
        raise InputError("empty file; expected a Live Link Face CSV header", path=path)
    header = [h.strip().lower() for h in rows[0]]
    col = {h: i for i, h in enumerate(header)}
    missing = [n for n in ARKIT_NAMES if n.lower() not in col]
    if missing:
        raise InputError(f"not a Live Link Face take: {len(missing)} ARKit columns missing "
                         f"({', '.join(missing[:4])}{', ...' if len(missing) > 4 else ''})", path=path, line=1)
    idx = [col[n.lower()] for n in ARKIT_NAMES]
    head_idx = [col.get(h) for h in HEAD_COLUMNS]
    weights, head, frames = [], [], []
    for line, r in enumerate(rows[1:], start=2):
        try:
            weights.append([float(r[i]) for i in idx])
            head.append([float(r[i]) if i is not None and i < len(r) and r[i].strip() else 0.0 for i in head_idx])
        except (ValueError, IndexError):
            raise InputError(f"expected {len(header)} numeric fields after the timecode", path=path,
                             line=line) from None
        m = _TIMECODE.match(r[col["timecode"]].strip()) if "timecode" in col and col["timecode"] < len(r) else None
        if m:
            frames.append(int(m.group(1)))
    w, h = np.array(weights).reshape(-1, 52), np.array(head).reshape(-1, 3)
    if not (np.isfinite(w).all() and np.isfinite(h).all()):
        raise InputError("weights and head angles must be finite numbers", path=path)
    if fps is None:
        fps = min(_RATES, key=lambda r: abs(r - (max(frames) + 1))) if frames and len(w) >= 24 else 60.0
    if not 0 < fps <= 240:
        raise InputError(f"fps must be in (0, 240], got {fps}", path=path)
    return ArkitTake(w, h, float(fps), name)


def take_stream(take: ArkitTake) -> FAPStream:
    """The take as a FAP stream at its fps: ARKit weights through the mapping table, head
    angles as head_pitch / head_yaw / head_roll (AU)."""
    stream = FAPStream.empty(len(take.weights), fps=take.fps, name=take.name.replace(" ", "_") or "arkit")
    faps = arkit_to_faps(take.weights)
    used = np.flatnonzero(np.any(faps != 0, axis=0) | (np.arange(68) + 1 >= 48) & (np.arange(68) + 1 <= 50))
    used = used[used >= 2]
    stream.values[:, used] = faps[:, used]
    for k, fap in enumerate(HEAD_COLUMNS.values()):
        stream.values[:, fap - 1] = take.head[:, k] * 1e5
    stream.mask[:, used] = True
    return stream
