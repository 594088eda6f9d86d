"""fitting.nonrigid.nricp: optimal-step non-rigid ICP with holes, borders and landmarks."""

import numpy as np

from fitting.nonrigid.nricp import control_graph, nricp
from headmodel.surface_distance import point_to_surface
from helpers.nricp_cases import bump_deform, dense_target, flat_grid


def _to_truth(Y, T, F):
    """(n,) distance of fitted vertices to the true surface (tangential sliding is free)."""
    return point_to_surface(Y, T, F)[0]


def test_fits_a_smooth_deformation_with_a_hole_and_no_pull_to_its_border():
    V, F = flat_grid()
    T = bump_deform(V)
    hole = ((25.0, -10.0), 14.0)
    P, N, border = dense_target(T, F, hole=hole)
    r = nricp(V, F, P, N, border)
    err = _to_truth(r.points, T, F)
    # over five samplings of the target (docs/thresholds_fitting.md): inner 0.003-0.004 mm,
    # hole p95 0.26-0.27, near the rim valid 0-0.09, error 0.22-0.24, displacement 1.85-1.96
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    in_hole = np.hypot(V[:, 0] - 25.0, V[:, 1] + 10.0) < 10.0
    assert np.median(err[inner & ~in_hole]) < 0.05
    # vertices over the hole follow their neighbours, not the hole's rim
    assert np.percentile(err[in_hole], 95) < 1.0
    assert not r.valid[in_hole].any()
    # just inside the rim: no data term (the closest scan points are border points), and
    # the vertices sit on the true surface and where the deformation puts them
    rho = np.hypot(V[:, 0] - 25.0, V[:, 1] + 10.0)
    near_rim = (rho > 10.0) & (rho < 13.0)
    assert r.valid[near_rim].mean() < 0.2
    assert err[near_rim].max() < 0.5
    assert np.linalg.norm(r.points - T, axis=1)[near_rim].max() < 3.0


def test_landmarks_are_honoured_to_half_a_millimetre():
    V, F = flat_grid()
    T = bump_deform(V)
    P, N, border = dense_target(T, F, hole=((-20.0, 15.0), 12.0))
    ids = np.array([820, 300, 1300, 700, 1000])
    target = T[ids] + [0.8, -0.6, 0.0]            # a tangential pull the surface alone would not give
    r = nricp(V, F, P, N, border, landmarks=(ids, target), landmark_weight=10.0)
    # 0.006-0.007 mm over five samplings; landmarks ignored leave the whole 1.0 mm pull
    assert np.linalg.norm(r.points[ids] - target, axis=1).max() < 0.5


def test_control_graph_blends_nodes_on_large_meshes():
    V, F = flat_grid(n=61)
    g = control_graph(V, F, max_nodes=800)
    assert 600 <= len(g.nodes) <= 800
    assert np.allclose(np.asarray(g.W.sum(axis=1)).ravel(), 1.0)
    assert g.W.shape == (len(V), len(g.nodes)) and len(g.edges) > len(g.nodes)
    small = control_graph(*flat_grid(n=11), max_nodes=800)
    assert len(small.nodes) == 121


def test_a_large_template_through_control_nodes_still_fits():
    V, F = flat_grid(n=71)
    T = bump_deform(V)
    P, N, border = dense_target(T, F)
    r = nricp(V, F, P, N, border, max_nodes=900)
    # five samplings: 0.0056-0.0057 mm to the truth, residual 0.0052-0.0055 mm
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    assert r.info["nodes"] <= 900
    assert np.median(_to_truth(r.points, T, F)[inner]) < 0.05
    assert np.nanmedian(r.residual[inner]) < 0.1
