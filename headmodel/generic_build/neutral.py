"""Measuring and enforcing the MPEG-4 neutral face on the MakeHuman head.

Neutral (mpeg4-fba.md 1.1): eyelids tangent to the iris, lips in contact.  Both are
measured as a viewer in front of the face sees them, by casting rays along -z:

* lids: on the vertical line x = pupil x, the eye opening is the run of rays around the
  pupil whose first hit is the eyeball, not the Face; the gap is the opening's top
  (bottom) minus the iris top (bottom).  Positive: sclera shows; negative: lid covers iris.
* lips: on the midline the contact loop's upper and lower vertices; gap = y_up - y_low.

The fix uses MakeHuman's own expression units (linear .target offsets), with weights
solved by Newton steps on the measured gaps, so the lids keep their designed shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .mhobj import read_target

__all__ = ["lid_gaps", "RayScene", "TargetSet", "solve_weights"]


class RayScene:
    """A few triangle meshes for first-hit ray queries (open3d RaycastingScene).

    meshes: {name: (points (n, 3), triangles (t, 3))}
    """

    def __init__(self, meshes: dict[str, tuple[np.ndarray, np.ndarray]]):
        import open3d as o3d

        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        self.ids = {}
        for name, (P, T) in meshes.items():
            gid = self.scene.add_triangles(np.asarray(P, np.float32), np.asarray(T, np.uint32))
            self.ids[gid] = name

    def first_hit(self, origins: np.ndarray, dirs: np.ndarray):
        """origins, dirs (r, 3) -> (names list (r,) or None, t (r,), triangle ids (r,), uv (r, 2))."""
        rays = np.concatenate([origins, dirs], axis=1).astype(np.float32)
        ans = self.scene.cast_rays(self._o3d.core.Tensor(rays))
        gid = ans["geometry_ids"].numpy()
        names = [self.ids.get(int(g)) for g in gid]
        return (names, ans["t_hit"].numpy().astype(np.float64),
                ans["primitive_ids"].numpy().astype(np.int64), ans["primitive_uvs"].numpy().astype(np.float64))


def lid_gaps(rays: RayScene, eye_name: str, pupil: np.ndarray, iris_radius: float,
             span: float = 9.0, step: float = 0.01) -> dict[str, float]:
    """Upper and lower lid gaps (mm) of one eye, plus the opening's top and bottom y.

    rays must hold the Face and this eye's mesh (as ``eye_name``).  pupil (3,).
    """
    ys = pupil[1] + np.arange(-span, span + step / 2, step)
    o = np.c_[np.full_like(ys, pupil[0]), ys, np.full_like(ys, pupil[2] + 200.0)]
    d = np.tile([0.0, 0.0, -1.0], (len(ys), 1))
    names = np.array(rays.first_hit(o, d)[0], dtype=object)
    open_ = names == eye_name
    mid = len(ys) // 2
    if not open_[mid]:
        raise ValueError(f"{eye_name}: the pupil is covered by the lids")
    up = mid
    while up + 1 < len(ys) and open_[up + 1]:
        up += 1
    lo = mid
    while lo - 1 >= 0 and open_[lo - 1]:
        lo -= 1
    top, bottom = ys[up] + step / 2, ys[lo] - step / 2
    return {"upper_gap": float(top - (pupil[1] + iris_radius)),
            "lower_gap": float((pupil[1] - iris_radius) - bottom),
            "opening_top": float(top), "opening_bottom": float(bottom)}


@dataclass
class TargetSet:
    """Named MakeHuman targets: {name: (index (k,), offset (k, 3) decimetres)}."""

    targets: dict[str, tuple[np.ndarray, np.ndarray]]

    @classmethod
    def read(cls, folder: Path, names: list[str]) -> "TargetSet":
        return cls({n: read_target(Path(folder) / f"{n}.target") for n in names})

    def apply(self, vertices: np.ndarray, weights: dict[str, float]) -> np.ndarray:
        """(N, 3) decimetres -> (N, 3) with V[index] += w * offset for every weighted target."""
        out = np.array(vertices, dtype=np.float64, copy=True)
        for name in sorted(weights):
            idx, d = self.targets[name]
            np.add.at(out, idx, weights[name] * d)
        return out


def solve_weights(measure, names: list[str], goal: np.ndarray, w0: np.ndarray | None = None,
                  iters: int = 4, h: float = 0.05) -> tuple[np.ndarray, list[np.ndarray]]:
    """Newton steps on weights w (k,) so that measure(w) (k,) reaches goal (k,).

    The Jacobian is taken by forward differences of size h; returns (w, history of
    measure values, first = at w0).
    """
    w = np.zeros(len(names)) if w0 is None else np.asarray(w0, dtype=np.float64)
    hist = [np.asarray(measure(w), dtype=np.float64)]
    for _ in range(iters):
        m = hist[-1]
        if np.max(np.abs(m - goal)) < 0.02:
            break
        J = np.empty((len(m), len(w)))
        for j in range(len(w)):
            e = np.zeros(len(w))
            e[j] = h
            J[:, j] = (np.asarray(measure(w + e)) - m) / h
        w = w + np.linalg.lstsq(J, goal - m, rcond=None)[0]
        hist.append(np.asarray(measure(w), dtype=np.float64))
    return w, hist
