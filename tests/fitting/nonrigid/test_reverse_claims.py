"""fitting.nonrigid.reverse and nricp's border slack: scan surface the template does not reach."""

import numpy as np
from scipy.spatial import cKDTree

from fitting.nonrigid.nricp import nricp
from fitting.nonrigid.reverse import merge_reverse, reverse_targets
from helpers.nricp_cases import bump_deform, dense_target, flat_grid


def _sheet(x0, x1, step, z=0.0):
    x, y = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(-10.0, 10.0 + 1e-9, step))
    P = np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]
    return P, np.tile([0.0, 0.0, 1.0], (len(P), 1))


def test_slide_claims_pull_a_rim_over_skin_it_does_not_cover():
    Y, Ny = _sheet(-20.0, 0.0, 2.0, z=0.5)          # the template stops at x = 0 ...
    P, N = _sheet(-20.0, 6.0, 0.5)                   # ... the scanned skin goes on to x = 6
    target = (P, N, None, cKDTree(P))
    mask = np.ones(len(Y), bool)
    rim = np.isclose(Y[:, 0], 0.0) & (np.abs(Y[:, 1]) < 8)
    count, U = reverse_targets(Y, Ny, target, 4.0, 0.5, mask, slide=mask)
    assert (U[rim, 0] > 1.0).all() and (count[rim] > count[~rim].mean()).all()
    assert np.allclose(U[count > 0, 2], 0.0)         # and onto the surface
    # on the tangent plane only (no slide): the rim is not pulled along the surface
    count, U = reverse_targets(Y, Ny, target, 4.0, 0.5, mask)
    assert np.allclose(U[count > 0, :2], Y[count > 0, :2]) and np.allclose(U[count > 0, 2], 0.0)
    # points that may not claim (the eyeball through the opening) do not
    count, _ = reverse_targets(Y, Ny, target, 4.0, 0.5, mask, sample=np.flatnonzero(P[:, 0] < 0.5),
                               slide=mask)
    assert count[rim].max() < count[~rim].max() * 1.5


def test_merge_reverse_weights_a_claimed_vertex_like_a_data_term():
    w = np.array([1.0, 0.0, 1.0])
    U = np.zeros((3, 3))
    count, Ur = np.array([4.0, 4.0, 0.0]), np.ones((3, 3))
    w2, U2 = merge_reverse(w, U, count, Ur, 1.0)
    assert np.allclose(w2, [2.0, 1.0, 1.0])
    assert np.allclose(U2, [[0.5] * 3, [1.0] * 3, [0.0] * 3])


def test_border_slack_keeps_data_over_the_scanned_side_of_a_rim():
    V, F = flat_grid()
    T = bump_deform(V)
    P, N, border = dense_target(T, F)
    cut = P[:, 0] < 10.0                              # the scan ends along x = 10
    P, N = P[cut], N[cut]
    from fitting.scan.cleaning import boundary_points

    border = boundary_points(P, N)
    strict = nricp(V, F, P, N, border)
    slack = nricp(V, F, P, N, border, border_slack=1.5)
    x = slack.points[:, 0]
    inner = (np.abs(V[:, 1]) < 45) & (x > 6.0) & (x < 10.0)   # within 4 mm of the rim, scanned
    beyond = (np.abs(V[:, 1]) < 45) & (x > 13.0)
    # strict keeps 0.51-0.63 of them over five samplings (docs/thresholds_fitting.md)
    assert slack.valid[inner].all() and strict.valid[inner].mean() < 0.7
    assert not slack.valid[beyond].any()


def test_reverse_claims_leave_a_plain_fit_as_good():
    V, F = flat_grid()
    T = bump_deform(V)
    P, N, border = dense_target(T, F, hole=((25.0, -10.0), 14.0))
    r = nricp(V, F, P, N, border, reverse_weight=1.0, reverse_stages=99, border_slack=1.0)
    inner = np.abs(V[:, :2]).max(axis=1) < 45
    in_hole = np.hypot(V[:, 0] - 25.0, V[:, 1] + 10.0) < 10.0
    from headmodel.surface_distance import point_to_surface

    err = point_to_surface(r.points, T, F)[0]
    # five samplings: 0.0040-0.0044 and 0.21-0.22 mm (docs/thresholds_fitting.md)
    assert np.median(err[inner & ~in_hole]) < 0.05
    assert np.percentile(err[in_hole], 95) < 1.0


def test_the_fit_claims_eyelids_only_with_skin_coloured_points():
    from fitting.scan.color_match import skin_like
    from fitting.scan.fit_scan import _reverse_options
    from fitting.scan.cleaning import ScanCloud

    C = np.tile([0.86, 0.69, 0.59], (100, 1))
    C[:5] = [0.2, 0.1, 0.1]                           # eyeball seen through the opening
    assert (skin_like(C) == (np.arange(100) >= 5)).all()
    face, lids = np.ones(10, bool), np.zeros(10, bool)
    lids[:3] = True
    P = np.zeros((100, 3))
    plain = _reverse_options(ScanCloud(P, None, None), face, lids, 1.5)
    assert "reverse_slide" not in plain and plain["border_slack"] == 1.5
    col = _reverse_options(ScanCloud(P, None, C), face, lids, 1.5)
    assert (col["reverse_slide"] == lids).all() and col["reverse_points"].sum() == 95
    assert col["reverse_weight"][0] > col["reverse_weight"][5]
