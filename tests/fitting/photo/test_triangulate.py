"""Two-view triangulation, single-view rays and the smooth deformation onto them."""

import numpy as np

from fitting.photo.triangulate import deform, node_constraints, ray_constraints, triangulate
from headmodel.camera import Camera


def _cams():
    front = Camera.look_at([0, 0, 900.0], [0, 0, 0], size=(1200, 900), fov_y_deg=25.0)
    side = Camera.look_at([900.0, 0, 0], [0, 0, 0], size=(1200, 900), fov_y_deg=22.0)
    return front, side


def test_triangulation_is_exact_without_noise_and_scales_with_it():
    rng = np.random.default_rng(0)
    X = rng.uniform(-80, 80, (200, 3))
    f, s = _cams()
    uf, us = f.project(X)[0], s.project(X)[0]
    Y, err = triangulate(f, s, uf, us)
    assert np.abs(Y - X).max() < 1e-6 and err.max() < 1e-6
    Y, err = triangulate(f, s, uf + rng.normal(0, 0.5, uf.shape), us + rng.normal(0, 0.5, us.shape))
    mm_per_px = 900.0 / f.K[0, 0]
    # over 30 draws: 0.62-0.72 mm-per-px, residual 0.22-0.29 px for 0.5 px noise (the old
    # lower bound 0.2 sat within 0.02 of it); a residual not computed would be 0
    # (docs/thresholds_fitting.md)
    assert np.median(np.linalg.norm(Y - X, axis=1)) < 1.5 * mm_per_px
    assert 0.15 < np.median(err) < 1.0


def test_ray_constraint_keeps_the_model_depth():
    f, _ = _cams()
    X = np.array([[10.0, -20.0, 40.0], [0.0, 5.0, -30.0]])
    uv = f.project(X)[0]
    near = X + np.array([[0, 0, 7.0], [0, 0, -4.0]])        # the model: right ray, other depth
    p, d = ray_constraints(f, uv, near)
    assert np.allclose(np.linalg.norm(d, axis=1), 1)
    assert np.allclose(f.project(p)[0], uv, atol=1e-6)          # on the ray
    assert np.abs(np.linalg.norm(p - f.center, axis=1) - np.linalg.norm(near - f.center, axis=1)).max() < 0.2


def test_node_constraints_reject_two_views_that_disagree():
    f, s = _cams()
    X = np.array([[0.0, 0, 50], [20.0, 10, 40], [-10.0, -20, 30], [5.0, 30, 60]])
    lab = np.arange(4)
    pts = {"front": f.project(X)[0], "side": s.project(X)[0]}
    pts["side"][3] += 15.0                                     # node 3: a wrong label in one view
    idx, tgt, ray, rep = node_constraints({"front": f, "side": s}, {"front": lab, "side": lab}, pts, X)
    tri = np.abs(ray).sum(axis=1) == 0
    assert set(idx[tri].tolist()) == {0, 1, 2}
    assert np.allclose(tgt[tri], X[idx[tri]], atol=1e-6)
    assert rep["nodes_rejected_two_view_mismatch"] == 1 and 3 not in idx.tolist()


def _plane(n=21, step=5.0):
    g = np.arange(n) * step
    x, y = np.meshgrid(g, g)
    V = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], 1)
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)
    return V, F, i


def test_deform_meets_point_handles_and_stays_smooth():
    V, F, i = _plane()
    h = np.array([i[5, 5], i[5, 15], i[15, 5], i[15, 15], i[10, 10]])
    tgt = V[h] + np.array([[0, 0, 3.0], [0, 0, 3.0], [0, 0, 3.0], [0, 0, 3.0], [0, 0, 6.0]])
    W = deform(V, F, h, tgt, weights=np.full(len(h), 100.0))
    assert np.abs(W[h] - tgt).max() < 0.1
    # smooth: the middle between two handles lies between their heights
    assert 3.0 <= W[i[10, 5], 2] <= 6.0 + 1e-6
    assert np.abs(W[:, :2] - V[:, :2]).max() < 0.5             # no sideways drift


def test_ray_handles_are_free_along_their_ray():
    V, F, i = _plane()
    h = np.array([i[5, 5], i[5, 15], i[15, 10]])
    ray = np.tile([0.0, 0.0, 1.0], (3, 1))                     # rays along z: depth unconstrained
    tgt = V[h] + np.array([[2.0, 0, 9.0], [2.0, 0, -9.0], [2.0, 0, 0]])
    W = deform(V, F, h, tgt, rays=ray, weights=np.full(3, 100.0))
    assert np.allclose(W[h, 0], V[h, 0] + 2.0, atol=0.05)       # moved across the ray
    assert np.abs(W[:, 2]).max() < 0.05                         # not along it
