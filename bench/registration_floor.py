"""How close the registration's motion prior can come to a capture's true motion at best.

A scan capture shows motion only along the surface normals; the registration takes the part
along the surface from its prior (:mod:`adt_synthesis.prior_fit`: generic tables at free
amplitudes) and corrects the rest along the normals.  The *floor* of that scheme is the
prior fitted to the *true* 3-D motion (which no scan shows), its amplitudes bounded as in
the scan fit: what is left along the surface then is left by any amplitudes a scan fit could
find, whatever the normal correction does.  Only the colour step
(:mod:`adt_synthesis.color_slide`) can go below it, and only where the skin's colour changes:
given the colour's gradient along the surface, the floor's part that moves no colour channel
by one 8-bit level (what a scan's colours cannot show at that vertex) is reported too.
"""

from __future__ import annotations

import numpy as np

__all__ = ["prior_floor"]

_STEPS = 8
# scan colours are stored as 8-bit channels (PLY uchar)
COLOUR_LEVEL = 1.0 / 255.0


def prior_floor(prior, true, region, normals, rotation, colour_gradient=None) -> dict | None:
    """{floor_mm, floor_along_surface_mm, amplitudes, ...}: the best family fit to the truth.

    prior    : adt_synthesis.prior_fit.MotionPrior (its wider copy ``prior.wide`` is tried too)
    true     : (V, 3) true displacement of every Face vertex, world frame (mm)
    region   : (V,) bool the vertices measured (the face region)
    normals  : (V, 3) unit normals of the fitted neutral, world frame
    rotation : (3, 3) the Face's local -> world rotation
    colour_gradient : (V, 3, K) the skin colour's gradient along the surface, world frame,
        channels in [0, 1] per mm (:func:`headmodel.geometry.vertex_gradient`), or None
    floor_mm is the mean |fit - true| over the region, floor_along_surface_mm the mean of its
    component along the surface (what a perfect normal correction would leave).  With a
    colour gradient, floor_unseen_by_colour_mm is the mean over the region of that component
    where it changes no colour channel by COLOUR_LEVEL, and unseen_share the share of the
    region's vertices where that holds.  None without a MotionPrior.
    """
    if prior is None or not hasattr(prior, "slopes"):
        return None
    best = None
    for p in (prior, prior.wide):
        if p is None:
            continue
        x = _fit(p, true, region, rotation)
        e = p.displacement(x) @ rotation.T - true
        along = e - np.einsum("ij,ij->i", e, normals)[:, None] * normals
        got = {"floor_mm": float(np.linalg.norm(e, axis=1)[region].mean()),
               "floor_along_surface_mm": float(np.linalg.norm(along, axis=1)[region].mean()),
               "amplitudes": np.round(x, 1).tolist(), "wide": p is not prior}
        if colour_gradient is not None:
            got.update(_unseen(along, colour_gradient, region))
        if best is None or got["floor_mm"] < best["floor_mm"]:
            best = got
    return best


def _unseen(along, colour_gradient, region) -> dict:
    """What of the residual along the surface (V, 3) moves no colour channel by one level."""
    change = np.abs(np.einsum("vi,vik->vk", along, colour_gradient)).max(axis=1)
    dark = change < COLOUR_LEVEL
    size = np.linalg.norm(along, axis=1)
    return {"floor_unseen_by_colour_mm": float((size * dark)[region].mean()),
            "unseen_share": float(dark[region].mean())}


def _fit(p, true, region, rotation) -> np.ndarray:
    """(K,) amplitudes: bounded Gauss-Newton on the 3-D error over the region."""
    from scipy.optimize import lsq_linear

    lo, hi = p.bounds()
    x = np.clip(np.asarray(p.x0, dtype=np.float64), lo, hi)
    for _ in range(_STEPS):
        J = p.slopes(x) @ rotation.T                          # (K, V, 3)
        r = (true - p.displacement(x) @ rotation.T)[region].ravel()
        A = J[:, region].reshape(len(x), -1).T
        step = lsq_linear(A, r, bounds=(lo - x, hi - x)).x
        x = np.clip(x + step, lo, hi)
        if np.abs(step).max() < 1e-3:
            break
    return x
