"""The colour-matched slide after the prior (adt_synthesis.color_slide): skin moved along a
surface that geometry cannot see is found from the colour, and the step is refused when it
does not lower the scan-side loss."""

import numpy as np

from adt_synthesis.color_slide import color_loss, color_slide
from helpers.prior_cases import sphere_cap as _sphere_cap

RADIUS = 60.0        # mm, the cap's sphere


def _cap():
    """A spherical cap, 80 mm across, 31 x 31 vertices: (V (n, 3), F (m, 3))."""
    return _sphere_cap(31, RADIUS)


def _color(X):
    """(n, 3) a skin pattern in [0, 1]: blobs about 8 mm across (lips, brows, freckles)."""
    s = np.sin(X[:, 0] / 4.0) * np.sin(X[:, 1] / 4.0)
    return np.clip(np.c_[0.6 + 0.25 * s, 0.45 + 0.2 * s, 0.35 + 0.1 * s], 0.0, 1.0)


def _slide(X, mm):
    """X (n, 3) on the sphere moved up along it by up to ``mm`` (a smooth bump): (n, 3)."""
    w = np.exp(-(X[:, 0] ** 2 + X[:, 1] ** 2) / (2 * 15.0 ** 2))
    Y = X + np.c_[np.zeros(len(X)), mm * w, np.zeros(len(X))]
    return Y * (RADIUS / np.linalg.norm(Y, axis=1, keepdims=True))


def _scan(X, colors, rng):
    """A dense scan of the sphere's points X (S, 3) with unit normals, depth noise 0.1 mm."""
    N = X / np.linalg.norm(X, axis=1, keepdims=True)
    return X + N * rng.normal(0.0, 0.1, (len(X), 1)), N, colors


def _skin_samples(rng, m=12000):
    """(m, 3) points of the skin before it moves, uniform over the cap."""
    xy = rng.uniform(-40, 40, (m, 2))
    return np.c_[xy, np.sqrt(RADIUS ** 2 - (xy ** 2).sum(axis=1))]


def test_color_slide_finds_a_slide_geometry_cannot_see():
    rng = np.random.default_rng(0)
    V, F = _cap()
    S = _skin_samples(rng)
    P, N, Cs = _scan(_slide(S, 3.0), _color(S), rng)     # the colour rides on the skin
    truth = _slide(V, 3.0)
    region = np.ones(len(V), bool)
    Y, info = color_slide(V, F, P, N, None, _color(V), Cs, region)
    assert info["accepted"]
    moving = np.linalg.norm(truth - V, axis=1) > 1.0
    before = np.linalg.norm(V - truth, axis=1)[moving].mean()
    after = np.linalg.norm(Y - truth, axis=1)[moving].mean()
    # 0.48-0.55 of the slide is left over 20 draws of the samples and noise, all of it
    # (1.0) when the colour finds nothing (docs/thresholds_synthesis.md)
    assert after < 0.7 * before
    assert info["color_loss"][1] < info["color_loss"][0]


def test_color_slide_leaves_a_fit_the_scan_agrees_with():
    rng = np.random.default_rng(1)
    V, F = _cap()
    S = _skin_samples(rng)
    P, N, Cs = _scan(S, _color(S), rng)                  # nothing moved
    region = np.ones(len(V), bool)
    Y, info = color_slide(V, F, P, N, None, _color(V), Cs, region)
    assert not info["accepted"]
    assert np.array_equal(Y, V)


def test_color_slide_holds_the_still_vertices():
    rng = np.random.default_rng(2)
    V, F = _cap()
    S = _skin_samples(rng)
    P, N, Cs = _scan(_slide(S, 3.0), _color(S), rng)
    still = V[:, 1] > 25.0                                # the top rows: a 'forehead'
    Y, info = color_slide(V, F, P, N, None, _color(V), Cs, np.ones(len(V), bool), still=still, force=True)
    assert info["accepted"]
    # 0.007-0.018 mm over 20 draws (docs/thresholds_synthesis.md)
    assert np.linalg.norm(Y - V, axis=1)[still].mean() < 0.2
    # ... while the free skin that slid does move (0.74-0.84 mm mean over the 20)
    free = ~still & (np.linalg.norm(_slide(V, 3.0) - V, axis=1) > 1.0)
    assert np.linalg.norm(Y - V, axis=1)[free].mean() > 0.4


def test_color_loss_counts_the_colour_mismatch():
    V, _ = _cap()
    C = _color(V)
    N = V / np.linalg.norm(V, axis=1, keepdims=True)
    same = color_loss(V, V, N, C, C, np.ones(len(V), bool))
    off = color_loss(V, V, N, C, _color(_slide(V, 3.0)), np.ones(len(V), bool))
    # the scan's colour is interpolated from its nearest points, so even a perfect match
    # leaves a little (the pattern's curvature between the points)
    assert same[0] < 0.25 * off[0] and off[0] > 0.01
    assert same[1] < 1e-12
