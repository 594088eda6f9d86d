"""The neutral skin texture (skin.png), painted through the Face's texture coordinates.

Per-vertex paint weights (lips, brows, cheeks, mouth and socket interiors) are spread
over the uv plane by linear interpolation on the tex-vertex positions, blended over a
skin tone with gentle, blurred noise (fixed seed: the same image every build).
"""

from __future__ import annotations

import numpy as np

__all__ = ["vertex_to_tex", "paint_skin", "SKIN_RGB"]

SKIN_RGB = np.array([222.0, 178.0, 152.0])
LIP_RGB = np.array([184.0, 100.0, 98.0])
BROW_RGB = np.array([92.0, 66.0, 50.0])
BLUSH_RGB = np.array([226.0, 150.0, 135.0])
INSIDE_RGB = np.array([140.0, 62.0, 62.0])


def vertex_to_tex(faces: np.ndarray, tex_faces: np.ndarray, n_tex: int) -> np.ndarray:
    """(n_tex,) Face vertex of every texture vertex (the quads pair them corner by corner)."""
    out = np.full(n_tex, -1, dtype=np.int64)
    out[tex_faces.reshape(-1)] = faces.reshape(-1)
    return out


def _blur(img, sigma):
    from scipy.ndimage import gaussian_filter

    return gaussian_filter(img, sigma, mode="wrap")


def paint_skin(tex_points: np.ndarray, tex_tris: np.ndarray, weights: dict[str, np.ndarray],
               size: int = 1024, seed: int = 8) -> np.ndarray:
    """(size, size, 3) uint8 image, row 0 at the top (v = 1).

    tex_points (T, 2) uv; tex_tris (k, 3) the Face's triangles in tex indices (weights are
    interpolated inside them only, never across the gaps between uv islands);
    weights {"lips", "brows", "blush", "inside"}: (T,) in [0, 1].
    """
    import matplotlib.tri as mtri

    g = (np.arange(size) + 0.5) / size
    U, Vv = np.meshgrid(g, 1.0 - g)
    tri = mtri.Triangulation(tex_points[:, 0], tex_points[:, 1], np.asarray(tex_tris))
    finder = tri.get_trifinder()
    maps = np.zeros((size, size, 4))
    for k, name in enumerate(("lips", "brows", "blush", "inside")):
        val = mtri.LinearTriInterpolator(tri, weights[name], trifinder=finder)(U, Vv)
        maps[..., k] = np.clip(np.ma.filled(val, 0.0), 0.0, 1.0)
    maps = np.stack([_blur(maps[..., k], 1.5) for k in range(4)], axis=-1)
    rng = np.random.default_rng(seed)
    low = _blur(rng.standard_normal((size, size)), 24.0)
    low = low / (np.abs(low).max() + 1e-12)
    fine = _blur(rng.standard_normal((size, size)), 1.2)
    fine = fine / (np.abs(fine).max() + 1e-12)
    img = SKIN_RGB + (9.0 * low + 3.0 * fine)[..., None] * np.array([1.0, 0.85, 0.8])
    for k, rgb, alpha in ((2, BLUSH_RGB, 0.35), (0, LIP_RGB, 1.0), (1, BROW_RGB, 0.85), (3, INSIDE_RGB, 1.0)):
        a = alpha * maps[..., k:k + 1]
        img = img * (1 - a) + rgb * a
    return np.clip(np.round(img), 0, 255).astype(np.uint8)
