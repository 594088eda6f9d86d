"""A sparse displacement matrix stored as dense blocks over vertex groups, for fast frames.

An ADT's compiled matrix has three rows per vertex and one column per (table, interval).  Its
nonzeros are spatially coherent: a table moves a connected region.  Split the moved vertices
into small spatially compact groups (kd bisection of the neutral points) and store, per group,
the dense column-major block over the union of the group's columns.  A frame reads, per block,
only the columns whose weight is not 0 (:mod:`headmodel._block_kernel`); a batch of frames is
one BLAS matrix product per block.  scipy's CSR product, by contrast, is compute bound at about
0.6 ns per nonzero here, and the blocks need no column indices, so float32 blocks are also
smaller than the CSR they replace.

A block only pays when it is dense enough: a dense entry costs about 0.2 ns (4 bytes at ~20 GB/s,
counted as if every column were used) and a block about 1.5 us, a CSR nonzero about 0.6 ns
(measured on this 2-core machine).  Groups that would not pay stay in one residual CSR matrix,
evaluated in the same frame, so a sparse real ADT is no slower than plain CSR.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from headmodel._block_kernel import accumulate_blocks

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
        self._blocks, cols, dense_rows, sparse_rows, data, r0, c0 = [], [], [], [], [], 0, 0
        for vertices in groups:
            rows = (3 * vertices[:, None] + np.arange(3)).ravel()
            sub = matrix[rows]
            used = np.unique(sub.indices)
            if layout == "sparse" or layout == "auto" and not _pays(len(rows) * len(used), sub.nnz):
                sparse_rows.append(rows)
                continue
            data.append(sub[:, used].toarray().astype(self.dtype).ravel(order="F"))
            self._blocks.append((r0, r0 + len(rows), c0, c0 + len(used)))
            cols.append(used)
            dense_rows.append(rows)
            r0, c0 = r0 + len(rows), c0 + len(used)
        self._data = np.concatenate(data) if data else np.zeros(0, self.dtype)
        self._cols = np.concatenate(cols).astype(np.int64) if cols else np.zeros(0, np.int64)
        self._rows = np.concatenate(dense_rows).astype(np.int64) if dense_rows else np.zeros(0, np.int64)
        sizes = [(r1 - r0) * (c1 - c0) for r0, r1, c0, c1 in self._blocks]
        self._data_ptr = np.concatenate([[0], np.cumsum(sizes, dtype=np.int64)])[:-1].astype(np.int64)
        self._row_ptr = np.array([0] + [b[1] for b in self._blocks], dtype=np.int64)
        self._col_ptr = np.array([0] + [b[3] for b in self._blocks], dtype=np.int64)
        keep = np.zeros(self.shape[0], dtype=bool)
        if sparse_rows:
            keep[np.concatenate(sparse_rows)] = True
        self.residual = sp.csr_matrix(sp.diags(keep.astype(np.float64)) @ matrix, dtype=self.dtype)
        self.residual.eliminate_zeros()
        self._has_residual = bool(self.residual.nnz)

    def block(self, b: int) -> np.ndarray:
        """Dense block b, (rows, columns) of ``data`` (a column-major view, no copy)."""
        r0, r1, c0, c1 = self._blocks[b]
        d0 = self._data_ptr[b]
        return self._data[d0:d0 + (r1 - r0) * (c1 - c0)].reshape(c1 - c0, r1 - r0).T

    @property
    def nbytes(self) -> int:
        """Bytes of the dense blocks, their row and column indices and the residual CSR."""
        r = self.residual
        return (self._data.nbytes + self._cols.nbytes + self._rows.nbytes
                + r.data.nbytes + r.indices.nbytes + r.indptr.nbytes)

    def matvec(self, w: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """w (C,) -> (3 V,) float64, plus ``base`` (3 V,) when given; columns of weight 0 are
        not read (see :mod:`headmodel._block_kernel`)."""
        w = np.ascontiguousarray(w, dtype=np.float64)
        out = np.zeros(self.shape[0]) if base is None else np.array(base, dtype=np.float64)
        if self._has_residual:
            out += self.residual @ w
        if self._blocks:
            accumulate_blocks(self._data, self._data_ptr, self._row_ptr, self._col_ptr,
                              self._rows, self._cols, w, out)
        return out

    def matmat(self, W: np.ndarray) -> np.ndarray:
        """W (N, C) -> (N, 3 V) float64, one dense matrix product (BLAS) per block."""
        W = np.asarray(W, dtype=self.dtype).reshape(-1, self.shape[1])
        wg = W[:, self._cols]
        y = np.empty((len(W), len(self._rows)), dtype=self.dtype)
        for b, (r0, r1, c0, c1) in enumerate(self._blocks):
            y[:, r0:r1] = wg[:, c0:c1] @ self.block(b).T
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
        for b, (r0, r1, c0, c1) in enumerate(self._blocks):
            dense = self.block(b)
            i, j = np.nonzero(dense)
            r.append(self._rows[r0 + i])
            c.append(self._cols[c0 + j])
            d.append(dense[i, j].astype(np.float64))
        return sp.csr_matrix((np.concatenate(d), (np.concatenate(r), np.concatenate(c))), shape=self.shape)
