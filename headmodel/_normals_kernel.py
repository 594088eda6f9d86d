"""The area-weighted normal sums of :func:`headmodel.geometry.vertex_normals`, compiled by numba.

``np.cross`` and ``np.add.at`` cost about 4 ms for a 4k-vertex face, which a player pays
for every animated mesh of every frame (a quarter of a 256 px frame once the rasterizer and
the shading are compiled).  The loop makes the same cross products and adds them to the
vertices in the same order as ``np.add.at`` (corner 0 of every triangle, then corner 1, then
corner 2), one IEEE operation at a time, so the sums are the same bits
(``tests/headmodel/test_normals_kernel.py``).

numba is imported on the first call, as in :mod:`headmodel._raster_kernel`.
"""

from __future__ import annotations


import numpy as np

from headmodel._jit import build_once, njit

__all__ = ["normal_sums"]

def _compile():
    @njit("void(f8[:, ::1], i8[:, ::1], f8[:, ::1])")
    def kernel(V, F, out):  # pragma: no cover (compiled)
        T = F.shape[0]
        n = np.empty((T, 3))
        for t in range(T):
            a, b, c = F[t, 0], F[t, 1], F[t, 2]
            ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
            vx, vy, vz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
            n[t, 0] = uy * vz - uz * vy
            n[t, 1] = uz * vx - ux * vz
            n[t, 2] = ux * vy - uy * vx
        for k in range(3):
            for t in range(T):
                i = F[t, k]
                out[i, 0] += n[t, 0]
                out[i, 1] += n[t, 1]
                out[i, 2] += n[t, 2]
    return kernel


def normal_sums(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """V (N, 3) float64, F (T, 3) int64 indices into V -> (N, 3) float64: at each vertex the sum
    of its triangles' cross products (twice their area along their normal)."""
    kernel = build_once("normal_sums", _compile)
    out = np.zeros((len(V), 3))
    kernel(np.ascontiguousarray(V, dtype=np.float64), np.ascontiguousarray(F, dtype=np.int64), out)
    return out
