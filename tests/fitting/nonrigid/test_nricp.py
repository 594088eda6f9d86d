"""fitting.nonrigid.nricp: optimal-step non-rigid ICP with holes, borders and landmarks."""

import numpy as np

from fitting.nonrigid.nricp import control_graph, nricp
from fitting.scan.cleaning import boundary_points
from headmodel.surface_distance import point_to_surface


def _to_truth(Y, T, F):
    """(n,) distance of fitted vertices to the true surface (tangential sliding is free)."""
    return point_to_surface(Y, T, F)[0]


def _grid(n=41, size=120.0):
    """A face-sized dome as a triangle mesh: V (n*n, 3) mm, F (2(n-1)^2, 3)."""
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
    z = 40.0 * np.exp(-(x ** 2 + y ** 2) / (2 * 45.0 ** 2)) + 12 * np.exp(-(x ** 2 + (y - 5) ** 2) / 120)
    V = np.c_[x.ravel(), y.ravel(), z.ravel()]
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    F = np.vstack([np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]])
    return V, F.astype(np.int64)


def _deform(V):
    """Smooth non-affine change: anisotropic scale and a low bump field (mm)."""
    W = V * [1.04, 0.97, 1.05]
    W[:, 2] += 2.5 * np.sin(V[:, 0] / 25.0) * np.cos(V[:, 1] / 30.0)
    W[:, 0] += 1.0 * np.sin(V[:, 1] / 40.0)
    return W


def _dense_target(V_true, F, step=1.0, hole=None, seed=0):
    """Points sampled densely (about one per step^2 mm^2) on the true surface, with normals,
    and a circular hole (centre (2,), radius) cut out; border flags from the cloud itself."""
    from headmodel.geometry import face_normals, triangle_areas
    rng = np.random.default_rng(seed)
    A = triangle_areas(V_true, F)
    n = int(A.sum() / step ** 2)
    tri = rng.choice(len(F), n, p=A / A.sum())
    u, v = rng.random((2, n))
    f = u + v > 1
    u[f], v[f] = 1 - u[f], 1 - v[f]
    a, b, c = (V_true[F[tri, k]] for k in range(3))
    P = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    N = face_normals(V_true, F)[tri]
    N *= np.sign(N[:, 2:3])
    if hole is not None:
        keep = np.hypot(P[:, 0] - hole[0][0], P[:, 1] - hole[0][1]) > hole[1]
        P, N = P[keep], N[keep]
    return P, N, boundary_points(P, N)


def test_fits_a_smooth_deformation_with_a_hole_and_no_pull_to_its_border():
    V, F = _grid()
    T = _deform(V)
    hole = ((25.0, -10.0), 14.0)
    P, N, border = _dense_target(T, F, hole=hole)
    r = nricp(V, F, P, N, border)
    err = _to_truth(r.points, T, F)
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
    V, F = _grid()
    T = _deform(V)
    P, N, border = _dense_target(T, F, hole=((-20.0, 15.0), 12.0))
    ids = np.array([820, 300, 1300, 700, 1000])
    target = T[ids] + [0.8, -0.6, 0.0]            # a tangential pull the surface alone would not give
    r = nricp(V, F, P, N, border, landmarks=(ids, target), landmark_weight=10.0)
    assert np.linalg.norm(r.points[ids] - target, axis=1).max() < 0.5


def test_control_graph_blends_nodes_on_large_meshes():
    V, F = _grid(n=61)
    g = control_graph(V, F, max_nodes=800)
    assert 600 <= len(g.nodes) <= 800
    assert np.allclose(np.asarray(g.W.sum(axis=1)).ravel(), 1.0)
    assert g.W.shape == (len(V), len(g.nodes)) and len(g.edges) > len(g.nodes)
    small = control_graph(*_grid(n=11), max_nodes=800)
    assert len(small.nodes) == 121


def test_a_large_template_through_control_nodes_still_fits():
    V, F = _grid(n=71)
    T = _deform(V)
    P, N, border = _dense_target(T, F)
    r = nricp(V, F, P, N, border, max_nodes=900)
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    assert r.info["nodes"] <= 900
    assert np.median(_to_truth(r.points, T, F)[inner]) < 0.05
    assert np.nanmedian(r.residual[inner]) < 0.1
