"""fitting.scan.profile: symmetry plane, nose tip and profile features of a head-like surface."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fitting.scan.profile import MPEG4_LABELS, facing_direction, nose_tip_candidates, nose_tip_index, profile_curve, symmetry_plane
from fitting.scan.features import profile_features
from fitting.scan.profile_reference import reference_profile


def _bump(x, y, cx, cy, sx, sy, h):
    return h * np.exp(-((x - cx) ** 2 / (2 * sx ** 2) + (y - cy) ** 2 / (2 * sy ** 2)))


def head_like(step=1.2, seed=0):
    """Front of a head-like surface (mm): ellipsoid, nose, lips, chin, eye sockets.
    returns points (N, 3), outward normals (N, 3), true nose tip (3,), true mouth (3,)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(-75, 75, step), np.arange(-110, 110, step))
    x = x.ravel() + rng.uniform(-0.3, 0.3, x.size)
    y = y.ravel() + rng.uniform(-0.3, 0.3, y.size)
    q = 1 - (x / 78.0) ** 2 - (y / 115.0) ** 2
    keep = q > 0.05
    x, y, q = x[keep], y[keep], q[keep]

    def height(x, y, q):
        z = 95.0 * np.sqrt(q)
        z += _bump(x, y, 0, 5, 8, 13, 20) + _bump(x, y, 0, -2, 5, 5, 4)        # nose, tip
        z += _bump(x, y, 0, -30, 14, 3.5, 5) + _bump(x, y, 0, -41, 13, 3.5, 5)  # lips
        z -= _bump(x, y, 0, -35.5, 12, 1.2, 2.5)                                 # mouth line
        z += _bump(x, y, 0, -66, 16, 8, 6)                                       # chin
        z -= _bump(x, y, 32, 30, 12, 8, 8) + _bump(x, y, -32, 30, 12, 8, 8)      # eye sockets
        return z

    z = height(x, y, q)
    P = np.c_[x, y, z]
    e = 0.05
    dzx = (height(x + e, y, 1 - ((x + e) / 78.0) ** 2 - (y / 115.0) ** 2) - z) / e
    dzy = (height(x, y + e, 1 - (x / 78.0) ** 2 - ((y + e) / 115.0) ** 2) - z) / e
    N = np.c_[-dzx, -dzy, np.ones_like(z)]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    front = N[:, 2] > 0.25          # a frontal range scan sees no grazing surface
    P, N = P[front], N[front]
    tip = P[np.argmax(np.where(np.abs(P[:, 0]) < 2, P[:, 2], -np.inf))]
    xs = np.zeros(1)
    mouth = np.array([0.0, -35.5, height(xs, np.array([-35.5]), 1 - (35.5 / 115.0) ** 2)[0]])
    return P, N, tip, mouth


def _posed(P, N, rotvec_deg, t=(3.0, -5.0, 40.0)):
    R = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    return P @ R.T + t, N @ R.T, R, np.asarray(t)


def test_symmetry_plane_of_a_frontal_head():
    P, N, tip, _ = head_like()
    n, m, score = symmetry_plane(P, N, facing_direction(N))
    assert abs(n[0]) > 0.999 and abs(m[0]) < 0.5 and score > 0.8


@pytest.mark.parametrize("rot", [(0, 0, 0), (0, 25, 0), (10, -20, 0), (-12, 18, 8)])
def test_nose_tip_within_2mm_in_poses_up_to_25_degrees(rot):
    P, N, tip, mouth = head_like()
    Q, M, R, t = _posed(P, N, rot)
    prof = profile_features(Q, M)
    found = prof.features["nose_tip"][0]
    # 0.48-1.58 mm over 40 draws of the jitter in these poses (docs/thresholds_fitting.md)
    assert np.linalg.norm(found - (R @ tip + t)) < 2.0
    assert prof.features["nose_tip"][1] > 0.5
    # 1.3-2.0 mm on 152 of 160 cases (40 draws x 4 poses); the other 8 put the mouth 11-12
    # mm up, under the nose, at the right ones' confidence: a miss of the method, reported
    # in docs/thresholds_fitting.md, not a spread for the bound to cover
    assert np.linalg.norm(prof.features["mouth"][0] - (R @ mouth + t)) < 3.0
    assert abs(prof.plane_normal @ (R @ [1.0, 0, 0])) > 0.995


def test_a_reference_profile_carries_features_over():
    P, N, tip, mouth = head_like()
    ref = reference_profile(P, N, {"nose_tip": tip, "mouth": mouth})
    assert abs(ref.heights["nose_tip"]) < 1e-9
    Q, M, R, t = _posed(P * 1.05, N, (0, 20, 0))
    prof = profile_features(Q, M, ref)
    # 1.35-2.39 mm over 30 draws of the jitter (2.0 failed one); a reference whose mouth is
    # marked 5 mm off carries 7.7-8.7 mm over (docs/thresholds_fitting.md, reference_profile)
    assert np.linalg.norm(prof.features["mouth"][0] - (R @ (1.05 * mouth) + t)) < 3.0
    assert set(MPEG4_LABELS) >= {"nose_tip", "mouth", "chin_bottom"}


def test_profile_curve_is_nan_where_there_is_no_data():
    P, N, _, _ = head_like()
    keep = ~((P[:, 1] > 50) & (P[:, 1] < 70))
    a, b = profile_curve(P[keep], np.zeros(3), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]),
                         np.array([1.0, 0, 0]))
    assert np.all(np.isnan(b[(a > 53) & (a < 67)]))
    assert np.all(np.isfinite(b[(a > -20) & (a < 20)]))


def closed_head(missed_rows=(), seed=0):
    """head_like's front plus the back of the head (the band of a whole-head scan holds
    both); front points in each missed_rows (lo, hi) height slice are dropped, as a level
    scanner's rows leave 1 mm bins empty.  returns points, normals, true nose tip."""
    P, N, tip, _ = head_like(seed=seed)
    rng = np.random.default_rng(seed + 1)
    x, y = np.meshgrid(np.arange(-75, 75, 1.2), np.arange(-110, 110, 1.2))
    x, y = x.ravel() + rng.uniform(-0.3, 0.3, x.size), y.ravel() + rng.uniform(-0.3, 0.3, y.size)
    q = 1 - (x / 78.0) ** 2 - (y / 115.0) ** 2
    x, y, q = x[q > 0.05], y[q > 0.05], q[q > 0.05]
    back = np.c_[x, y, -95.0 * np.sqrt(q)]
    nb = np.c_[x / 78.0 ** 2, y / 115.0 ** 2, back[:, 2] / 95.0 ** 2]
    nb /= np.linalg.norm(nb, axis=1, keepdims=True)
    drop = np.zeros(len(P), bool)
    for lo, hi in missed_rows:
        drop |= (P[:, 1] >= lo) & (P[:, 1] < hi)
    return np.vstack([P[~drop], back]), np.vstack([N[~drop], nb]), tip


@pytest.mark.parametrize("use_reference", [False, True])
def test_a_level_whole_head_scan_with_missed_rows_keeps_its_nose(use_reference):
    # rows missed on the forehead left the back of the head as those bins' outermost point:
    # dips 190 mm deep made the forehead the most prominent bump (a frontal scan refused)
    rows = [(c, c + 1.6) for c in (12.0, 24.0, 36.0, 48.0, 60.0)]
    P, N, tip = closed_head(rows)
    ref = None
    if use_reference:
        P0, N0, tip0, mouth0 = head_like()
        ref = reference_profile(P0, N0, {"nose_tip": tip0, "mouth": mouth0})
    prof = profile_features(P, N, ref)
    # 0.41-1.33 mm over 40 draws, either way (docs/thresholds_fitting.md)
    assert np.linalg.norm(prof.features["nose_tip"][0] - tip) < 2.0
    assert prof.features["nose_tip"][1] > 0.5
    a_tip, b_tip = (tip - prof.plane_point) @ prof.up, (tip - prof.plane_point) @ prof.facing
    near = np.abs(prof.curve_a - a_tip) < 70.0
    assert np.nanmin(prof.curve_b[near]) > b_tip - 50.0  # no bin took its depth from the back


def test_nose_tip_is_no_curve_end_at_a_hole_rim():
    # a hole over the upper forehead: the curve below the top of the head ends at the hole's
    # rim, 20 mm above which the curve is far behind; only the nose stands out on both sides
    a = np.arange(-100.0, 130.0)
    b = 100.0 - 0.0015 * a ** 2 + 12.0 * np.exp(-(a + 40.0) ** 2 / (2 * 6.0 ** 2))
    b -= np.where(a > 85.0, 0.06 * (a - 85.0) ** 2, 0.0)      # over the top of the head
    b[(a > 60.0) & (a < 82.0)] = np.nan                       # the hole
    assert abs(a[nose_tip_index(a, b)] + 40.0) <= 2.0
    assert abs(a[nose_tip_candidates(a, b)[0]] + 40.0) <= 2.0


def test_a_head_rolled_30_degrees_finds_its_plane_and_nose():
    # yaw -15, pitch -10, roll 32: out of reach of mirror ICP from the unrolled starts
    P, N, tip = closed_head()
    R = Rotation.from_euler("yxz", (-15, -10, 32), degrees=True).as_matrix()
    t = np.array([3.0, -5.0, 40.0])
    Q, M = P @ R.T + t, N @ R.T
    prof = profile_features(Q, M)
    assert abs(prof.plane_normal @ (R @ [1.0, 0, 0])) > 0.995
    # over 40 draws of the surface's jitter the tip lies 0.42-2.45 mm off (this draw 0.65;
    # the old 2.0 mm bound failed 2 of them), the plane out of reach puts it tens of mm off
    # (docs/thresholds_fitting.md)
    assert np.linalg.norm(prof.features["nose_tip"][0] - (R @ tip + t)) < 3.5


def test_stray_points_in_front_of_the_face_do_not_move_the_nose():
    # 5 % stray returns 5-80 mm in front of the face: the working cloud drops them (radius
    # outlier removal), and the profile's spike test drops any single one left in a bin
    from fitting.scan.cleaning import ScanCloud, working_cloud

    P, N, tip = closed_head()
    rng = np.random.default_rng(3)
    k = rng.choice(len(P), len(P) // 20, replace=False)
    k = k[N[k, 2] > 0.3]
    S = P[k] + N[k] * rng.uniform(5.0, 80.0, len(k))[:, None]
    w = working_cloud(ScanCloud(np.vstack([P, S]), np.vstack([N, N[k]])), 1.5)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(P).query(w.points)
    # over 40 draws: 0-1.2 % of the strays kept, the tip 0.52-1.58 mm off (docs/thresholds_fitting.md)
    assert np.sum(d > 3.0) < 0.05 * len(S)
    prof = profile_features(w.points, w.normals)
    assert np.linalg.norm(prof.features["nose_tip"][0] - tip) < 2.0
