"""The same surface point on two touching sheets (closed lips): point_to_surface_near."""

import numpy as np
import pytest

from headmodel.surface_correspondence import edge_graph, point_to_surface_near
from headmodel.surface_distance import point_to_surface


def _folded_strip(n_x=4, n_y=21, step=2.0, gap=0.2):
    """Two parallel sheets gap mm apart (z = 0 and z = gap), joined only along y = max:
    a U-shaped fold like closed lips.  Returns V (2 n_x n_y, 3), F, index of sheet A's
    vertex (i, j)."""
    xs, ys = np.arange(n_x) * step, np.arange(n_y) * step
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    A = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    B = A + [0.0, 0.0, gap]
    V = np.concatenate([A, B])
    idx = np.arange(n_x * n_y).reshape(n_x, n_y)
    F = []
    for off in (0, n_x * n_y):
        for i in range(n_x - 1):
            for j in range(n_y - 1):
                a, b, c, d = idx[i, j] + off, idx[i + 1, j] + off, idx[i + 1, j + 1] + off, idx[i, j + 1] + off
                F += [(a, b, c), (a, c, d)]
    for i in range(n_x - 1):                   # the fold: A's last row to B's last row
        a, b = idx[i, -1], idx[i + 1, -1]
        F += [(a, b, b + n_x * n_y), (a, b + n_x * n_y, a + n_x * n_y)]
    return V, np.array(F, dtype=np.int64), idx


def test_query_next_to_the_other_sheet_stays_on_its_own():
    V, F, idx = _folded_strip()
    own = idx[1:3, 2:6].ravel()                # far from the fold (graph distance >= 30 mm)
    P = V[own] + [0.3, 0.2, 0.15]              # nearer sheet B (0.05 mm) than A (0.15 mm)
    plain = point_to_surface(P, V, F)
    assert np.all(F[plain[2]].min(axis=1) >= len(V) // 2), "plain closest point is on sheet B"
    dist, closest, tri, bary = point_to_surface_near(P, V, F, own, 5.0)
    assert np.all(F[tri].max(axis=1) < len(V) // 2)
    np.testing.assert_allclose(dist, 0.15, atol=1e-9)
    np.testing.assert_allclose(closest, P - [0.0, 0.0, 0.15], atol=1e-9)
    np.testing.assert_allclose(np.einsum("nk,nkc->nc", bary, V[F[tri]]), closest, atol=1e-9)


def test_within_reach_the_plain_answer_is_kept():
    V, F, idx = _folded_strip()
    own = idx[1:3, -1]                         # on the fold: sheet B is a step away
    P = V[own] + [0.3, -0.5, 0.15]
    plain = point_to_surface(P, V, F)
    near = point_to_surface_near(P, V, F, own, 5.0)
    for a, b in zip(plain, near):
        np.testing.assert_array_equal(a, b)


def test_radius_per_query_and_nothing_in_reach():
    V, F, idx = _folded_strip()
    own = np.array([idx[1, 2], idx[2, 3]])
    P = V[own] + [0.3, 0.2, 0.15]
    d_far, *_ = point_to_surface_near(P, V, F, own, np.array([100.0, 5.0]))
    np.testing.assert_allclose(d_far, [0.05, 0.15], atol=1e-9)   # 100 mm reaches sheet B
    d0, *_ = point_to_surface_near(P, V, F, own, 0.0)            # only the own vertex's triangles
    np.testing.assert_allclose(d0, 0.15, atol=1e-9)


def test_edge_graph_lengths_and_bad_near():
    V, F, idx = _folded_strip(n_x=2, n_y=2)
    G = edge_graph(V, F)
    assert G.shape == (len(V), len(V)) and (G != G.T).nnz == 0
    assert G[idx[0, 0], idx[1, 0]] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="near"):
        point_to_surface_near(V[:2], V, F, np.array([0, len(V)]), 1.0)
    with pytest.raises(ValueError, match="near"):
        point_to_surface_near(V[:2], V, F, np.array([0]), 1.0)
