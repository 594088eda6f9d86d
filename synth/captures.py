"""Expression captures of a synthetic subject and their truth on disk.

Files (``SUBJECT/`` relative):

- ``captures/<key>_<value>.obj`` and ``.wrl``: same-topology exports of the whole head at
  that amplitude (every node, generic vertex order), in the subject's declared unit,
  in the neutral's model frame (no head motion); geometry only (no materials or UVs).
- ``captures/<key>_<value>_scan.ply``: a simulated range scan of the same head, with its
  own random pose, in the subject's unit.
- ``truth/expressions.npz``: for every motion key, ``<key>/amplitudes`` (n,) the dense
  amplitudes (0, every capture, and ``dense`` evenly spaced values per side), and per
  moving mesh ``<key>/<mesh>/vertices`` (m,) int64 and ``<key>/<mesh>/displacement``
  (n, m, 3) float64 mm from the truth neutral (world frame).  Vertices not listed stay put.
- ``truth/captures.json``: per capture its files, kind/fap/name/value, the motion key and
  the index of its amplitude in the key's ``amplitudes``, and the capture scan's pose.

Keys are FAP names (``open_jaw``), ``expression_joy`` and ``viseme_aa``; values are
written as integers (``open_jaw_360``), negative with a leading ``m`` (``raise_l_i_eyebrow_m60``).
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_bytes
from headmodel.makehuman.expressions import trajectory_points
from headmodel.scenegraph import Transform

__all__ = ["capture_stem", "file_key", "dense_amplitudes", "save_npz", "expressions_npz", "export_scene"]


def file_key(key: str) -> str:
    """Motion key -> file-name part ('expression:joy' -> 'expression_joy')."""
    return key.replace(":", "_")


def capture_stem(key: str, value: float) -> str:
    v = int(round(value))
    return f"{file_key(key)}_{'m' if v < 0 else ''}{abs(v)}"


def dense_amplitudes(a_min: float, a_max: float, captures: list[float], dense: int) -> np.ndarray:
    """(n,) sorted unique amplitudes: 0, the captures, and ``dense`` steps on each used side."""
    vals = [0.0, *captures]
    if a_max > 0:
        vals += list(np.linspace(0, a_max, dense + 1)[1:])
    if a_min < 0 and any(c < 0 for c in captures):
        vals += list(np.linspace(0, a_min, dense + 1)[1:])
    return np.unique(np.round(np.asarray(vals, dtype=np.float64), 9))


def save_npz(path: Path, arrays: dict) -> None:
    """np.savez_compressed with fixed zip timestamps, so equal arrays give equal bytes (atomic)."""

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, b.getvalue())
    atomic_write_bytes(path, buf.getvalue())


def expressions_npz(model, key: str, amplitudes: np.ndarray, tol: float = 1e-9) -> dict:
    """The ``<key>/...`` arrays of truth/expressions.npz for one motion (module docstring)."""

    disp = {m: [] for m in model.world0}
    for a in amplitudes:
        pts = trajectory_points(model, key, float(a))
        for m in disp:
            disp[m].append(pts[m] - model.world0[m])
    k = file_key(key)
    out = {f"{k}/amplitudes": np.asarray(amplitudes, dtype=np.float64)}
    for m, d in disp.items():
        D = np.stack(d)
        moving = np.flatnonzero(np.abs(D).max(axis=(0, 2)) > tol)
        if len(moving):
            out[f"{k}/{m}/vertices"] = moving.astype(np.int64)
            out[f"{k}/{m}/displacement"] = D[:, moving]
    return out


def export_scene(scene, unit_mm: float):
    """A copy of ``scene`` for same-topology export: geometry only (no materials, no texture
    coordinates), points in the subject unit.

    unit_mm : millimetres per declared unit; the whole head is wrapped in a scaling
              Transform (DEF ``Units``) unless the unit is mm, so VRML keeps node frames.
    """

    out = scene.copy()
    for shape, _ in out.shapes():
        shape.appearance = None
        shape.geometry.tex_points = shape.geometry.tex_index = None
    if unit_mm != 1.0:
        out.roots = [Transform("Units", list(out.roots), scale=np.full(3, 1.0 / unit_mm))]
    return out
