"""A sparse displacement matrix stored as dense row blocks, for BLAS-speed frames.

An ADT's compiled matrix has three rows per vertex and one column per (table, interval).  Its
nonzeros are spatially coherent: a table moves a connected region.  Split the moved vertices
into small spatially compact groups (kd bisection of the neutral points) and store, per group,
the dense block over the union of the group's columns.  A frame is then one small dense
matrix-vector product per block (BLAS, SIMD) instead of scipy's scalar CSR loop, which is
compute bound at about 0.6 ns per nonzero here; the blocks also need no column indices, so
float32 blocks are smaller than the CSR they replace.

A block only pays when it is dense enough: a dense entry costs about 0.2 ns (4 bytes at ~20 GB/s)
and a block call about 1.5 us, a CSR nonzero about 0.6 ns (measured on this 2-core machine).
Groups that would not pay stay in one residual CSR matrix, evaluated in the same frame, so a
sparse real ADT is no slower than plain CSR and a dense one runs at BLAS speed.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["RowBlocks", "spatial_groups"]

_NS_DENSE_ENTRY, _NS_CSR_NONZERO, _NS_BLOCK_CALL = 0.2, 0.6, 1500.0


def spatial_groups(points: np.ndarray, index: np.ndarray, max_size: int) -> list[np.ndarray]:
    """Split ``index`` into groups of at most ``max_size`` by median cuts of the longest side.

    points : (V, 3) float64; index : (n,) int64 vertices to split.
    returns list of (n_g,) int64, in kd-leaf order (neighbouring groups are near in space).
    """
    out, stack = [], [np.asarray(index, dtype=np.int64)]
    while stack:
        group = stack.pop()
        if len(group) <= max_size:
            if len(group):
                out.append(group)
            continue
        p = points[group]
        axis = int(np.argmax(np.ptp(p, axis=0)))
        half = len(group) // 2
        part = np.argpartition(p[:, axis], half)
        stack += [group[part[half:]], group[part[:half]]]
    return out


def _pays(n_entries: int, nnz: int) -> bool:
    """Whether a dense block of n_entries beats CSR on its nnz nonzeros (cost model above)."""
    return _NS_DENSE_ENTRY * n_entries + _NS_BLOCK_CALL < _NS_CSR_NONZERO * nnz


class RowBlocks:
    """A (3 V, C) matrix as dense blocks over vertex groups; see the module doc.

    shape    : (3 V, C)
    dtype    : storage dtype of the blocks and the residual (results are float64)
    nnz      : nonzeros of the matrix it was built from
    residual : scipy.sparse.csr_matrix (3 V, C), the rows of groups kept sparse
    """

    def __init__(self, matrix: sp.csr_matrix, points: np.ndarray, *, dtype=np.float32,
                 max_vertices: int = 256, layout: str = "auto"):
        """matrix : (3 V, C) sparse; points : (V, 3) neutral points, for the grouping;
        layout : "auto" (each group by the cost model above), "dense" or "sparse" (all groups)."""
        if layout not in ("auto", "dense", "sparse"):
            raise ValueError(f"layout must be auto, dense or sparse, not {layout!r}")
        matrix = sp.csr_matrix(matrix)
        self.shape, self.dtype, self.nnz = matrix.shape, np.dtype(dtype), int(matrix.nnz)
        per_vertex = np.diff(matrix.indptr).reshape(-1, 3).sum(axis=1)
        groups = spatial_groups(points, np.flatnonzero(per_vertex), max_vertices)
        self._blocks, cols, dense_rows, sparse_rows, r0, c0 = [], [], [], [], 0, 0
        for vertices in groups:
            rows = (3 * vertices[:, None] + np.arange(3)).ravel()
            sub = matrix[rows]
            used = np.unique(sub.indices)
            if layout == "sparse" or layout == "auto" and not _pays(len(rows) * len(used), sub.nnz):
                sparse_rows.append(rows)
                continue
            dense = np.ascontiguousarray(sub[:, used].toarray(), dtype=self.dtype)
            self._blocks.append((r0, r0 + len(rows), c0, c0 + len(used), dense))
            cols.append(used)
            dense_rows.append(rows)
            r0, c0 = r0 + len(rows), c0 + len(used)
        self._cols = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        self._rows = np.concatenate(dense_rows) if dense_rows else np.zeros(0, np.int64)
        keep = np.zeros(self.shape[0], dtype=bool)
        if sparse_rows:
            keep[np.concatenate(sparse_rows)] = True
        self.residual = sp.csr_matrix(sp.diags(keep.astype(np.float64)) @ matrix, dtype=self.dtype)
        self.residual.eliminate_zeros()
        self._has_residual = bool(self.residual.nnz)
        starts = np.array([b[2] for b in self._blocks], dtype=np.int64)
        self._starts = starts if len(starts) else np.zeros(1, np.int64)

    @property
    def nbytes(self) -> int:
        """Bytes of the dense blocks, their row and column indices and the residual CSR."""
        r = self.residual
        return (sum(b[4].nbytes for b in self._blocks) + self._cols.nbytes + self._rows.nbytes
                + r.data.nbytes + r.indices.nbytes + r.indptr.nbytes)

    def matvec(self, w: np.ndarray) -> np.ndarray:
        """w (C,) -> (3 V,) float64; blocks whose columns all have weight 0 are skipped."""
        wg = np.asarray(w, dtype=self.dtype)[self._cols]
        active = np.add.reduceat(wg != 0, self._starts) if len(wg) else ()
        y = np.empty(len(self._rows), dtype=self.dtype)
        for (r0, r1, c0, c1, dense), n_active in zip(self._blocks, active):
            if n_active:
                np.dot(dense, wg[c0:c1], out=y[r0:r1])
            else:
                y[r0:r1] = 0
        out = self.residual @ np.asarray(w, dtype=np.float64) if self._has_residual else np.zeros(self.shape[0])
        out[self._rows] = y                       # dense rows are disjoint from residual rows
        return out

    def matmat(self, W: np.ndarray) -> np.ndarray:
        """W (N, C) -> (N, 3 V) float64, one dense matrix product per block."""
        W = np.asarray(W, dtype=self.dtype).reshape(-1, self.shape[1])
        wg = W[:, self._cols]
        y = np.empty((len(W), len(self._rows)), dtype=self.dtype)
        for r0, r1, c0, c1, dense in self._blocks:
            y[:, r0:r1] = wg[:, c0:c1] @ dense.T
        if self._has_residual:
            out = np.asarray((self.residual @ W.T.astype(np.float64)).T, order="C")
        else:
            out = np.zeros((len(W), self.shape[0]))
        out[:, self._rows] = y
        return out

    def tocsr(self) -> sp.csr_matrix:
        """The stored matrix as float64 CSR (the block values; for inspection and tests)."""
        res = self.residual.tocoo()
        r, c, d = [res.row], [res.col], [res.data.astype(np.float64)]
        for r0, r1, c0, c1, dense in self._blocks:
            i, j = np.nonzero(dense)
            r.append(self._rows[r0 + i])
            c.append(self._cols[c0 + j])
            d.append(dense[i, j].astype(np.float64))
        return sp.csr_matrix((np.concatenate(d), (np.concatenate(r), np.concatenate(c))), shape=self.shape)
