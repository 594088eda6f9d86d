"""A user's landmarks in the orders users have: MPEG-4 FDP names, iBUG 68 or FLAME's 51.

landmarks.json is one of
- an object by FDP label, ``{"9.3": [x, y, z], ...}`` (the project's own form);
- a list of 68 points ``[[x, y, z], ...]`` in the iBUG 300-W order (dlib, face-alignment,
  Mediapipe's 68 subset), or an object ``{"ibug68": [...]}``;
- a list of 51 points in FLAME's landmark order (iBUG 68 without the 17 jaw-line points,
  ``landmark_embedding.npy``), or ``{"flame51": [...]}``;
3-D points in the scan's frame and unit.  The points with a clear MPEG-4 counterpart (eye
and mouth corners, brows, nose tip and base, lip middles, chin) are mapped to it; the
others (jaw line, nose ridge, eyelids) have none and are left out.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.feature_points import fdp_table

__all__ = ["IBUG68_TO_FDP", "FLAME51_OFFSET", "landmarks_from_json", "read_landmarks"]

# iBUG 0-based index -> FDP label (iBUG's "right" is the subject's right, MPEG-4's too)
IBUG68_TO_FDP = {8: "2.1", 17: "4.6", 19: "4.4", 21: "4.2", 22: "4.1", 24: "4.3", 26: "4.5",
                 30: "9.3", 33: "9.15", 36: "3.12", 39: "3.8", 42: "3.11", 45: "3.7",
                 48: "8.4", 51: "8.1", 54: "8.3", 57: "8.2"}
FLAME51_OFFSET = 17  # FLAME's landmark i is iBUG's i + 17


def _points(rows, n: int, what: str, path) -> np.ndarray:
    P = np.asarray(rows, dtype=np.float64)
    if P.shape != (n, 3) or not np.all(np.isfinite(P)):
        raise InputError(f"{what} landmarks must be {n} finite [x, y, z] points (got shape {P.shape})", path=path)
    return P


def landmarks_from_json(data, *, path=None) -> dict[str, np.ndarray]:
    """FDP label -> (3,) from parsed landmarks.json ``data`` in any of the accepted forms."""

    order = None
    if isinstance(data, dict) and set(data) <= {"ibug68", "flame51"} and len(data) == 1:
        order, rows = next(iter(data.items()))
    elif isinstance(data, list):
        order, rows = {68: "ibug68", 51: "flame51"}.get(len(data)), data
        if order is None:
            raise InputError(f"a landmark list must have 68 (iBUG) or 51 (FLAME) points, got {len(data)}", path=path)
    if order == "ibug68":
        P = _points(rows, 68, "iBUG 68", path)
        return {lab: P[i] for i, lab in IBUG68_TO_FDP.items()}
    if order == "flame51":
        P = _points(rows, 51, "FLAME 51", path)
        return {lab: P[i - FLAME51_OFFSET] for i, lab in IBUG68_TO_FDP.items() if i >= FLAME51_OFFSET}
    if not isinstance(data, dict):
        raise InputError("landmarks must be an object by FDP label, or a list of 68 or 51 points", path=path)
    try:
        out = {str(k): np.asarray(v, dtype=np.float64).reshape(3) for k, v in data.items()}
    except (ValueError, TypeError) as e:
        raise InputError(f"not a landmarks file ({{\"9.3\": [x, y, z], ...}}): {e}", path=path) from None
    unknown = sorted(set(out) - set(fdp_table()))
    if unknown:
        raise InputError(f"unknown feature point labels {', '.join(unknown)}", path=path)
    return out


def read_landmarks(path) -> dict[str, np.ndarray]:
    """landmarks.json at ``path`` -> FDP label -> (3,); InputError naming the file."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"not a landmarks file: {e}", path=path) from None
    return landmarks_from_json(data, path=path)
