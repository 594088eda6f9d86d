"""RowBlocks: a sparse matrix as dense row blocks gives the same products as scipy's CSR."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from headmodel._row_blocks import RowBlocks, spatial_groups


def _patchy(rng, n_vertices=300, n_cols=24, patch=60, pts=None):
    """(matrix (3V, C), points (V, 3)): each column moves a spatial patch, as ADT tables do."""
    pts = rng.normal(size=(n_vertices, 3)) if pts is None else pts
    rows, cols, vals = [], [], []
    for c in range(n_cols):
        near = np.argsort(np.linalg.norm(pts - pts[rng.integers(n_vertices)], axis=1))[:patch]
        r = (3 * near[:, None] + np.arange(3)).ravel()
        rows.append(r), cols.append(np.full(len(r), c)), vals.append(rng.normal(size=len(r)))
    m = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * n_vertices, n_cols))
    return m, pts


def test_spatial_groups_partition_and_size():
    pts = np.random.default_rng(0).uniform(size=(1000, 3))
    groups = spatial_groups(pts, np.arange(1000), 64)
    assert all(0 < len(g) <= 64 for g in groups)
    assert np.array_equal(np.sort(np.concatenate(groups)), np.arange(1000))
    # compact: a group spans much less than the whole cube
    assert np.median([np.ptp(pts[g], axis=0).max() for g in groups]) < 0.5


@pytest.mark.parametrize("layout", ["auto", "dense", "sparse"])
@pytest.mark.parametrize("dtype,tol", [(np.float64, 1e-12), (np.float32, 1e-5)])
def test_products_match_csr(dtype, tol, layout):
    rng = np.random.default_rng(1)
    m, pts = _patchy(rng)
    blocks = RowBlocks(m, pts, dtype=dtype, max_vertices=32, layout=layout)
    assert (blocks.residual.nnz == 0) == (layout == "dense")
    assert blocks.nnz == m.nnz and blocks.shape == m.shape
    w = rng.normal(size=m.shape[1])
    w[::3] = 0                                                  # inactive columns
    np.testing.assert_allclose(blocks.matvec(w), m @ w, atol=tol * np.abs(m).max() * m.shape[1])
    W = rng.normal(size=(5, m.shape[1]))
    np.testing.assert_allclose(blocks.matmat(W), (m @ W.T).T, atol=tol * np.abs(m).max() * m.shape[1])
    back = blocks.tocsr()
    assert abs(back - m).max() <= tol * np.abs(m).max()


@pytest.mark.parametrize("layout", ["dense", "sparse"])
def test_untouched_rows_and_all_zero_weights_give_zero(layout):
    m = sp.csr_matrix(([1.0, 2.0, 3.0], ([0, 1, 2], [0, 0, 1])), shape=(9, 2))   # vertex 0 only
    blocks = RowBlocks(m, np.eye(3), dtype=np.float64, layout=layout)
    np.testing.assert_array_equal(blocks.matvec([1.0, 1.0]), [1, 2, 3, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(blocks.matvec([0.0, 0.0]), np.zeros(9))
    np.testing.assert_array_equal(blocks.matmat([[1.0, 1.0], [0.0, 2.0]])[1], [0, 0, 6, 0, 0, 0, 0, 0, 0])
    empty = RowBlocks(sp.csr_matrix((9, 2)), np.eye(3))
    np.testing.assert_array_equal(empty.matvec([1.0, 2.0]), np.zeros(9))
    assert empty.matmat(np.ones((4, 2))).shape == (4, 9) and empty.nbytes <= 4 * 10   # indptr only


def test_auto_layout_keeps_dense_overlaps_dense_and_sparse_patches_sparse():
    rng = np.random.default_rng(2)
    u, v = rng.uniform(0, 2 * np.pi, 3000), np.arccos(rng.uniform(-1, 1, 3000))
    sphere = np.stack([np.sin(v) * np.cos(u), np.sin(v) * np.sin(u), np.cos(v)], 1)  # a surface, like a face
    heavy = RowBlocks(_patchy(rng, 3000, 60, 1500, sphere)[0], sphere)   # 60 tables over half the surface
    light = RowBlocks(_patchy(rng, 3000, 60, 20, sphere)[0], sphere)     # 60 small separate regions
    assert heavy.residual.nnz < 0.1 * heavy.nnz and heavy.nbytes < 0.8 * _csr_bytes(heavy.tocsr())
    assert light.residual.nnz == light.nnz and light.nbytes == _csr_bytes(light.residual)


def _csr_bytes(m):
    return m.data.nbytes + m.indices.nbytes + m.indptr.nbytes


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 8), st.integers(1, 16), st.integers(0, 2**31 - 1))
def test_random_sparsity_patterns(n_vertices, n_cols, max_vertices, seed):
    rng = np.random.default_rng(seed)
    dense = rng.normal(size=(3 * n_vertices, n_cols)) * (rng.uniform(size=(3 * n_vertices, n_cols)) < 0.3)
    blocks = RowBlocks(sp.csr_matrix(dense), rng.normal(size=(n_vertices, 3)), dtype=np.float64,
                       max_vertices=max_vertices)
    w = rng.normal(size=n_cols) * (rng.uniform(size=n_cols) < 0.6)
    np.testing.assert_allclose(blocks.matvec(w), dense @ w, atol=1e-12)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_matvec_adds_to_base_and_skips_only_zero_weights(dtype):
    rng = np.random.default_rng(3)
    m, pts = _patchy(rng)
    blocks = RowBlocks(m, pts, dtype=dtype, max_vertices=32, layout="dense")
    base = rng.normal(size=m.shape[0])
    np.testing.assert_array_equal(blocks.matvec(np.zeros(m.shape[1]), base=base), base)
    for c in range(m.shape[1]):                 # each column alone: nothing else may leak in
        w = np.zeros(m.shape[1])
        w[c] = 2.0
        np.testing.assert_allclose(blocks.matvec(w, base=base) - base, 2.0 * m[:, c].toarray().ravel(),
                                   atol=1e-5 if dtype == np.float32 else 1e-12)
    assert base.flags.writeable and not np.shares_memory(blocks.matvec(w, base=base), base)
