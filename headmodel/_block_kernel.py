"""The single-frame product of :class:`headmodel._row_blocks.RowBlocks`, compiled by numba.

A frame of an ADT gives weight to fewer than half of its (table, interval) columns: a table's
value lies on one side of 0 and inside one interval, so the intervals beyond it and the other
side's are 0.  BLAS cannot skip them: a row-major block is read whole.  Here the blocks are
column-major and each column with weight 0 is skipped, so a frame reads only the columns it
uses, and the accumulation of a block's rows stays in L1.  Measured on the benchmark's dense
ADT (42 % of the columns used per frame): 180 us a frame against 330 us for the same blocks
through BLAS.

numba is imported on the first call, not with :mod:`headmodel`: the import costs about half a
second that a command which never plays a frame should not pay.  ``cache=True`` keeps the
compiled kernel next to this file (or in numba's user cache) between processes.
"""

from __future__ import annotations

import numpy as np

from headmodel._jit import build_once, njit

__all__ = ["accumulate_blocks"]

def _compile():
    sigs = [f"void({t}[::1], i8[::1], i8[::1], i8[::1], i8[::1], i8[::1], f8[::1], f8[::1])" for t in ("f4", "f8")]

    @njit(sigs, fastmath=True)
    def kernel(data, data_ptr, row_ptr, col_ptr, rows, cols, w, out):  # pragma: no cover (compiled)
        n_max = 0
        for b in range(len(row_ptr) - 1):
            n_max = max(n_max, row_ptr[b + 1] - row_ptr[b])
        acc = np.empty(n_max, dtype=data.dtype)
        for b in range(len(row_ptr) - 1):
            r0, nr = row_ptr[b], row_ptr[b + 1] - row_ptr[b]
            acc[:nr] = 0
            for k in range(col_ptr[b], col_ptr[b + 1]):
                wk = w[cols[k]]
                if wk != 0:
                    start = data_ptr[b] + (k - col_ptr[b]) * nr
                    column = data[start:start + nr]       # a slice: LLVM then vectorizes the loop
                    wk = data.dtype.type(wk)
                    for i in range(nr):
                        acc[i] += wk * column[i]
            for i in range(nr):
                out[rows[r0 + i]] += acc[i]
    return kernel


def accumulate_blocks(data: np.ndarray, data_ptr: np.ndarray, row_ptr: np.ndarray, col_ptr: np.ndarray,
                      rows: np.ndarray, cols: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """out[rows of block b] += block_b @ w[cols of block b], for every block, in place.

    data     : (n_entries,) float32 or float64, the column-major blocks one after another
    data_ptr : (B,) int64 start of block b in ``data``
    row_ptr  : (B + 1,) int64, block b's rows are ``rows[row_ptr[b]:row_ptr[b + 1]]``
    col_ptr  : (B + 1,) int64, block b's columns are ``cols[col_ptr[b]:col_ptr[b + 1]]``
    rows     : (R,) int64 output rows; cols : (K,) int64 columns of w
    w        : (C,) float64 weights; out : (3 V,) float64, added to
    """
    build_once("adt_blocks", _compile)(data, data_ptr, row_ptr, col_ptr, rows, cols, w, out)
