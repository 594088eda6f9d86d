"""Skin colour as a correspondence cue for the non-rigid fit.

Geometry alone says nothing about where a vertex sits *along* a smooth surface, so the fit's
feature points slide (eye corners, mouth corners, brows).  A coloured scan does say it where
the skin's colour changes (lips, brows, eyelids): the generic head's texture, sampled at each
skin vertex, is matched against the scan's point colours.  Each set has its own per-channel
median taken out (the template's over the face region, the scan's over all its points), so a
subject's overall skin tone does not matter, only the pattern.  ``fitting.nonrigid.nricp`` uses the
cue only when the two agree (``nricp_color_agreement`` in the fit's metrics).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel.image_sampling import sample_bilinear, texture_pixels

__all__ = ["template_vertex_colors", "normalise_colors", "skin_like"]


def template_vertex_colors(scene, skin: str = "Face", base_dir=None) -> np.ndarray | None:
    """(V_skin, 3) colours in [0, 1] of the skin mesh's vertices from its texture (each
    vertex at its first texture coordinate), or None without a readable texture."""
    import imageio.v3 as iio

    shape = next((s for s, _ in scene.shapes() if s.geometry is scene.node(skin)), None)
    ifs = scene.node(skin)
    app = getattr(shape, "appearance", None)
    if app is None or not app.texture_url or ifs.tex_points is None:
        return None
    if base_dir is None:
        from headmodel.generic import generic_dir

        base_dir = generic_dir()
    path = Path(app.texture_url)
    path = path if path.is_absolute() else Path(base_dir) / path
    try:
        img = iio.imread(path)
    except (OSError, ValueError):
        return None
    if img.ndim != 3 or img.shape[2] < 3:
        return None
    img = img[:, :, :3].astype(np.float64) / (255.0 if img.dtype == np.uint8 else 65535.0)
    first = np.zeros(ifs.n_points, np.int64)
    first[ifs.face_index] = ifs.tex_index if ifs.tex_index is not None else ifs.face_index
    uv = np.asarray(ifs.tex_points, float)[first]
    return np.clip(sample_bilinear(img, *texture_pixels(uv, img.shape)), 0.0, 1.0)


def normalise_colors(C: np.ndarray, region: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) colours minus their per-channel median over ``region`` (bool (N,)): the skin
    tone is taken out, the pattern (lips, brows) kept in colour units."""
    C = np.asarray(C, float)
    R = C if region is None or not np.any(region) else C[region]
    return C - np.median(R, axis=0)


def skin_like(C: np.ndarray, tol: float = 0.1) -> np.ndarray:
    """(N,) bool: colours C (N, 3) in [0, 1] within ``tol`` of their per-channel median, the
    skin of a head scan (eyes, hair, brows and lips lie further; on the synthetic scans every
    eyeball point does, 2-3 % of the skin's)."""
    C = np.asarray(C, float)
    return np.linalg.norm(C - np.median(C, axis=0), axis=1) < tol
