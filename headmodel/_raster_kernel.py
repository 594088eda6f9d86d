"""The z-buffer loop of :func:`headmodel.raster.rasterize`, compiled by numba.

The numpy path makes every (triangle, pixel of its bounding box) candidate as arrays and
resolves depth with ``np.maximum.at``: about 60 % of a 256 px frame of a head (20 ms of 35).
A loop over the same triangles and candidates in the same order, with the same arithmetic
(the per-triangle set-up included, another 40 % of the numpy path's time), needs no
temporaries and gives the same bytes: each product and sum is one IEEE operation as in numpy
(no ``fastmath``, so LLVM contracts nothing into an FMA), and a pixel goes to the last
candidate whose inverse depth is at least the best so far, which is the last candidate at the
maximum, the numpy path's tie rule.  ``tests/headmodel/test_raster_kernel.py`` compares both.

numba is imported on the first call, not with :mod:`headmodel` (half a second a command that
draws nothing should not pay); ``cache=True`` keeps the compiled loop between processes.
"""

from __future__ import annotations


import numpy as np

from headmodel._jit import build_once, njit

__all__ = ["raster_loop"]

def _compile():
    sig = "void(f8[:, ::1], f8[::1], i8[:, ::1], i8, i8, f8, f8[::1], i8[::1], f8[:, ::1])"

    @njit(sig)
    def kernel(xy, inv_z, F, width, height, eps, best, tri_buf, bary):  # pragma: no cover (compiled)
        for t in range(F.shape[0]):
            i0, i1, i2 = F[t, 0], F[t, 1], F[t, 2]
            w0, w1, w2 = inv_z[i0], inv_z[i1], inv_z[i2]
            if not (w0 > 0 and w1 > 0 and w2 > 0):
                continue
            x0, y0, x1, y1, x2, y2 = xy[i0, 0], xy[i0, 1], xy[i1, 0], xy[i1, 1], xy[i2, 0], xy[i2, 1]
            if not (np.isfinite(x0) and np.isfinite(y0) and np.isfinite(x1) and np.isfinite(y1)
                    and np.isfinite(x2) and np.isfinite(y2)):
                continue
            e1x, e1y, e2x, e2y = x1 - x0, y1 - y0, x2 - x0, y2 - y0
            det = e1x * e2y - e1y * e2x
            if not abs(det) > 1e-12:
                continue
            lox = min(max(np.ceil(min(x0, x1, x2)), 0.0), width - 1.0)
            loy = min(max(np.ceil(min(y0, y1, y2)), 0.0), height - 1.0)
            hix = min(max(np.floor(max(x0, x1, x2)), -1.0), width - 1.0)
            hiy = min(max(np.floor(max(y0, y1, y2)), -1.0), height - 1.0)
            if hix < lox or hiy < loy:
                continue
            c2, c3, c4, c5 = e2y / det, -e2x / det, -e1y / det, e1x / det
            c7, c8 = w1 - w0, w2 - w0
            for py in range(int(loy), int(hiy) + 1):
                ry = py - y0
                for px in range(int(lox), int(hix) + 1):
                    rx = px - x0
                    b1 = c2 * rx + c3 * ry
                    b2 = c4 * rx + c5 * ry
                    if b1 >= -eps and b2 >= -eps and b1 + b2 <= 1.0 + eps:
                        w = w0 + c7 * b1 + c8 * b2
                        pix = py * width + px
                        if w >= best[pix]:
                            best[pix] = w
                            tri_buf[pix] = t
                            bary[pix, 0] = b1
                            bary[pix, 1] = b2
    return kernel


def raster_loop(xy: np.ndarray, inv_z: np.ndarray, F: np.ndarray, width: int, height: int, eps: float,
                best: np.ndarray, tri_buf: np.ndarray, bary: np.ndarray) -> None:
    """Draw the triangles F into the buffers, in place, in the order of F.

    xy (N, 2) float64 pixel coordinates; inv_z (N,) float64 1/depth (<= 0: the triangle is
    dropped); F (T, 3) int64; eps the inside test's tolerance; best (H*W,) float64 inverse
    depth so far; tri_buf (H*W,) int64; bary (H*W, 2) float64 (b1, b2) of the winner.
    """
    kernel = build_once("zbuffer", _compile)
    kernel(np.ascontiguousarray(xy, dtype=np.float64), np.ascontiguousarray(inv_z, dtype=np.float64),
            np.ascontiguousarray(F, dtype=np.int64), int(width), int(height), float(eps), best, tri_buf, bary)
