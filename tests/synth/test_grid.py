"""The painted grid: edge loops of a quad mesh, every step-th loop, grid nodes."""

from __future__ import annotations

import numpy as np
import pytest

from synth.grid import edge_loops, grid_edges, grid_nodes


def _plane(n: int):
    idx = np.arange(n * n).reshape(n, n)
    q = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    return np.full(len(q), 4), q.ravel(), idx


def _cylinder(rows: int, cols: int):
    idx = np.arange(rows * cols).reshape(rows, cols)
    nxt = np.roll(idx, -1, axis=1)
    q = np.stack([idx[:-1], nxt[:-1], nxt[1:], idx[1:]], -1).reshape(-1, 4)
    return np.full(len(q), 4), q.ravel(), idx


def test_interior_lines_of_a_plane_are_single_loops():
    sizes, index, idx = _plane(7)
    edges, loop, _ = edge_loops(sizes, index)
    e = {tuple(x): l for x, l in zip(edges.tolist(), loop.tolist())}
    row3 = {e[tuple(sorted((idx[3, c], idx[3, c + 1])))] for c in range(6)}
    col2 = {e[tuple(sorted((idx[r, 2], idx[r + 1, 2])))] for r in range(6)}
    assert len(row3) == 1 and len(col2) == 1 and row3 != col2


def test_every_second_loop_on_a_cylinder():
    sizes, index, idx = _cylinder(9, 12)
    g = grid_edges(sizes, index, seed_vertex=int(idx[4, 0]), step=2)
    rings = {tuple(sorted((idx[r, c], idx[r, (c + 1) % 12]))) for r in range(9) for c in range(12)}
    kept_rings = {r for r in range(9) if tuple(sorted((idx[r, 0], idx[r, 1]))) in set(map(tuple, g.tolist()))}
    assert kept_rings == {0, 2, 4, 6, 8}
    # the vertical loops (columns) alternate as well: 6 of 12 columns
    vertical = [tuple(x) for x in g.tolist() if tuple(x) not in rings]
    cols = {int(np.argwhere(idx == a)[0][1]) for a, _ in vertical}
    assert len(cols) == 6 and all((c - min(cols)) % 2 == 0 for c in cols)
    nodes = grid_nodes(g, idx.size)
    assert set(nodes.tolist()) >= {int(idx[4, c]) for c in cols}


def test_step_one_keeps_every_edge():
    sizes, index, _ = _plane(5)
    edges, _, _ = edge_loops(sizes, index)
    assert len(grid_edges(sizes, index, step=1)) == len(edges)
    with pytest.raises(ValueError):
        grid_edges(sizes, index, step=0)
