"""fitting.scan.color_match and nricp's colour correspondences: colour fixes tangential sliding."""

import numpy as np

from fitting.scan.color_match import normalise_colors, template_vertex_colors
from fitting.nonrigid.nricp import nricp


def _plane(n=31, size=90.0):
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
    V = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)]
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    F = np.vstack([np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]).astype(np.int64)
    return V, F


def _spot(P, centre):
    """(N, 3) skin colour with a red spot (sigma 8 mm) at centre (2,)."""
    g = np.exp(-((P[:, 0] - centre[0]) ** 2 + (P[:, 1] - centre[1]) ** 2) / (2 * 8.0 ** 2))
    return np.c_[0.86 - 0.1 * g, 0.69 - 0.4 * g, 0.59 - 0.3 * g]


def test_colour_matching_moves_a_vertex_along_the_surface_to_its_colour():
    V, F = _plane()
    rng = np.random.default_rng(0)
    P = np.c_[rng.uniform(-55, 55, (30000, 2)), np.zeros(30000)]
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    shift = np.array([4.0, -2.0])
    Ct, Cs = normalise_colors(_spot(V, (0, 0))), normalise_colors(_spot(P, shift))
    i = int(np.argmin(np.linalg.norm(V[:, :2], axis=1)))
    plain = nricp(V, F, P, N, None, refine_steps=0)
    col = nricp(V, F, P, N, None, refine_steps=0, colors=(Ct, Cs), color_weight=80.0, color_stages=4)
    # five draws of the samples (docs/thresholds_fitting.md): plain 2e-14 mm, colour leaves
    # 0.19-0.27 of the shift, agreement 0.92-0.93, garbage -0.03-0.03
    assert np.linalg.norm(plain.points[i, :2]) < 0.5                  # geometry: no cue
    # colour: most of the way (the uniform skin around the spot holds the rest back)
    assert np.linalg.norm(col.points[i, :2] - shift) < 0.4 * np.linalg.norm(shift)
    assert np.abs(col.points[:, 2]).max() < 0.05                      # still on the surface
    assert col.info["color_agreement"] > 0.3
    garbage = nricp(V, F, P, N, None, refine_steps=0, color_weight=80.0, color_stages=4,
                    colors=(Ct, normalise_colors(rng.random((len(P), 3)))))
    assert garbage.info["color_agreement"] < 0.1                     # not the pattern: off
    np.testing.assert_allclose(garbage.points, plain.points, atol=1e-6)


def test_normalise_colors_takes_out_the_tone():
    C = np.random.default_rng(1).uniform(0.4, 0.6, (100, 3))
    a, b = normalise_colors(C), normalise_colors(C + 0.1)
    np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(np.median(a, axis=0), 0.0, atol=1e-12)


def test_generic_head_texture_colours_show_red_lips():
    from headmodel.generic import load_generic_head

    scene, _ = load_generic_head()
    C = template_vertex_colors(scene, "Face")
    assert C.shape == (len(scene.node("Face").points), 3)
    assert C.min() >= 0.0 and C.max() <= 1.0
    assert np.mean(C[:, 0] - C[:, 1] > 0.25) > 0.005   # lips (and mouth) redder than skin
