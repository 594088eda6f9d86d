"""fitting.scan.initial_scaling: the seed's similarity + piecewise vertical + horizontal wrap."""

import numpy as np
from scipy.spatial.transform import Rotation

from fitting.scan.initial_scaling import (landmark_similarity, scale_horizontally, scale_vertically,
                                     vertical_knots, wrap_factors)
from fitting.rigid import similarity_matrix, transform_points


def test_similarity_on_named_landmarks():
    rng = np.random.default_rng(0)
    names = ["9.3", "2.1", "8.1", "8.2", "11.1"]
    g = {k: rng.normal(size=3) * 40 for k in names}
    M = similarity_matrix(1.1, Rotation.from_rotvec([0, 0.2, 0.05]).as_matrix(), [1, 2, 3])
    s = {k: transform_points(M, p[None])[0] for k, p in g.items()}
    s["extra"] = np.zeros(3)
    assert np.allclose(landmark_similarity(g, s), M, atol=1e-9)


def test_vertical_map_hits_the_scan_heights_and_keeps_slope_one_outside():
    g = {"chin_bottom": -70.0, "mouth": -35.0, "nose_tip": 0.0, "nose_base": -3.0, "forehead": 70.0}
    s = {"chin_bottom": -80.0, "mouth": -38.0, "nose_tip": 2.0, "nose_base": -2.0, "forehead": 75.0}
    kf, kt = vertical_knots(g, s)
    assert list(kf) == [-70.0, -35.0, -3.0, 70.0]  # the nose tip is too close to the base to scale by
    Y = np.c_[np.zeros(6), [-70.0, -35.0, -3.0, 70.0, -100.0, 100.0], np.zeros(6)]
    out = scale_vertically(Y, kf, kt)
    assert np.allclose(out[:4, 1], [-80, -38, -2, 75])
    assert np.isclose(out[4, 1], -110.0) and np.isclose(out[5, 1], 105.0)
    y = np.linspace(-100, 100, 401)
    assert np.all(np.diff(scale_vertically(np.c_[0 * y, y, 0 * y], kf, kt)[:, 1]) > 0)


def test_vertical_knots_drop_a_folding_feature():
    g = {"a": -50.0, "b": 0.0, "c": 50.0}
    s = {"a": -50.0, "b": 60.0, "c": 50.0}
    kf, kt = vertical_knots(g, s)
    assert list(kf) == [-50.0, 50.0]


def _cylinder_face(half_width_of_y, n=20000, seed=0):
    rng = np.random.default_rng(seed)
    y = rng.uniform(-80, 80, n)
    th = rng.uniform(-np.pi / 2, np.pi / 2, n)
    w = half_width_of_y(y)
    return np.c_[w * np.sin(th), y, 60 * np.cos(th)]


def test_horizontal_wrap_recovers_the_width_per_band_even_with_a_cheek_missing():
    gen = _cylinder_face(lambda y: 70.0 + 0 * y)
    scan = _cylinder_face(lambda y: 70.0 * (1.0 + 0.1 * (y > 0)), seed=1)
    scan = scan[~((scan[:, 0] < -20) & (np.abs(scan[:, 1]) < 40))]   # a hole over one cheek
    c, f = wrap_factors(gen, scan, z_cut=0.0, y_range=(-80, 80), band_mm=10)
    assert np.all(np.abs(f[c < -20] - 1.0) < 0.02)
    assert np.all(np.abs(f[c > 20] - 1.1) < 0.02)
    out = scale_horizontally(np.array([[10.0, 60.0, 0.0], [10.0, -60.0, 0.0]]), c, f)
    assert np.isclose(out[0, 0], 11.0, atol=0.2) and np.isclose(out[1, 0], 10.0, atol=0.2)


def test_vertical_knots_drop_a_wrong_lowest_feature_not_the_ones_above_it():
    # a weak chin found 12 mm too high must not become the anchor the mouth and lips fail against
    g = {"chin_boss": -56.0, "lower_lip": -40.0, "upper_lip": -28.0, "nose_base": -6.0, "forehead": 60.0}
    s = {"chin_boss": -44.0, "lower_lip": -41.0, "upper_lip": -29.0, "nose_base": -6.0, "forehead": 61.0}
    conf = {"chin_boss": 0.43, "lower_lip": 0.56, "upper_lip": 0.47, "nose_base": 0.81, "forehead": 0.91}
    kf, kt = vertical_knots(g, s, weights=conf)
    assert list(kf) == [-40.0, -28.0, -6.0, 60.0]
    # the more confident of two features closer than min_gap_mm stands for both
    kf, _ = vertical_knots({"a": 0.0, "b": 3.0, "c": 40.0}, {"a": 0.0, "b": 3.0, "c": 40.0},
                           weights={"a": 0.2, "b": 0.9, "c": 1.0})
    assert list(kf) == [3.0, 40.0]
