"""Skin textures fixed to a mesh, for captures whose colour moves with the skin.

A scanner with a colour camera sees more than shape: freckles, moles and pores, the lip
border, brows.  These textures are made on a neutral mesh (its rest positions) and read at
each scan hit through the hit's triangle and barycentric coordinates, so a capture of the
deformed mesh shows the same freckle where that skin went (``range_scan(..., texture=)``).

- ``plain``: an even skin tone with a slow blush (no features to track: the texture step
  must leave such a capture alone);
- ``freckled``: that tone plus dark spots scattered over the surface (area-weighted), of
  random radius and darkness, ``per_cm2`` of them per square centimetre;
- ``dotted``: that tone plus dark dots painted about ``DOT_SPACING_MM`` apart, as motion
  capture paints them (any colour: drawn per seed, dark against the skin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SkinTexture", "skin_texture", "TEXTURES"]

TEXTURES = ("plain", "freckled", "dotted")
DOT_SPACING_MM = 10.0


@dataclass(frozen=True)
class SkinTexture:
    """A texture on rest mesh V (n, 3) mm, F (m, 3); call it with (tri (K,), bary (K, 3))."""

    V: np.ndarray
    F: np.ndarray
    tone: np.ndarray             # (3,) RGB of the skin
    blush: np.ndarray            # (4, 3) slow waves: (kx, ky, kz) per mm and a phase
    spots: np.ndarray            # (k, 3) centres on the rest surface, mm
    radius: np.ndarray           # (k,) mm
    darkness: np.ndarray         # (k,) in [0, 1]

    def __call__(self, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
        X = np.einsum("sk,skd->sd", bary, self.V[self.F[tri]])
        wave = np.sin(X @ self.blush[:3].T + self.blush[3]).mean(axis=1)
        C = self.tone[None] * (1.0 + 0.06 * wave[:, None])
        if len(self.spots):
            d, j = cKDTree(self.spots).query(X, k=4)
            dark = np.max(self.darkness[j] * np.exp(-0.5 * (d / self.radius[j]) ** 2), axis=1)
            C = C * (1.0 - dark[:, None] * np.array([0.55, 0.7, 0.8]))
        return np.clip(C, 0.0, 1.0)


def skin_texture(V: np.ndarray, F: np.ndarray, kind: str, seed: int, *, per_cm2: float = 3.0) -> SkinTexture:
    """A ``kind`` (one of TEXTURES) texture on V (n, 3) mm, F (m, 3), drawn from ``seed``."""
    if kind not in TEXTURES:
        raise ValueError(f"unknown texture {kind!r} (one of {', '.join(TEXTURES)})")
    rng = np.random.default_rng(seed)
    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    tone = np.array([0.80, 0.60, 0.50]) * rng.uniform(0.55, 1.1)       # light to dark skin
    blush = np.vstack([rng.normal(0, 1 / 40.0, (3, 3)), rng.uniform(0, 2 * np.pi, (1, 3))])
    spots = np.zeros((0, 3))
    if kind == "freckled":
        A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        area = 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=1)
        k = int(area.sum() / 100.0 * per_cm2)
        t = rng.choice(len(F), k, p=area / area.sum())
        r = np.sqrt(rng.uniform(size=k))
        s = rng.uniform(size=k)
        spots = (1 - r)[:, None] * A[t] + (r * (1 - s))[:, None] * B[t] + (r * s)[:, None] * C[t]
    if kind == "dotted":
        spots = _spread(_area_samples(V, F, rng, 20 * int(_area(V, F).sum() / DOT_SPACING_MM ** 2)), DOT_SPACING_MM)
        k = len(spots)
        return SkinTexture(V, F, tone, blush, spots, rng.uniform(0.9, 1.3, k), rng.uniform(0.75, 0.9, k))
    k = len(spots)
    return SkinTexture(V, F, tone, blush, spots, rng.uniform(0.8, 2.0, k), rng.uniform(0.25, 0.6, k))


def _area(V, F):
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def _area_samples(V, F, rng, k):
    """(k, 3) points uniform over the surface's area."""
    A = _area(V, F)
    t = rng.choice(len(F), k, p=A / A.sum())
    r, s = np.sqrt(rng.uniform(size=k)), rng.uniform(size=k)
    return (1 - r)[:, None] * V[F[t, 0]] + (r * (1 - s))[:, None] * V[F[t, 1]] + (r * s)[:, None] * V[F[t, 2]]


def _spread(P, spacing):
    """The points of P (k, 3), in order, none nearer than ``spacing`` to an earlier kept one
    (a greedy Poisson-disk thinning, as a painter spaces dots)."""
    tree, keep = cKDTree(P), np.ones(len(P), bool)
    for i in range(len(P)):
        if keep[i]:
            near = np.asarray(tree.query_ball_point(P[i], spacing), np.int64)
            keep[near[near > i]] = False
    return P[keep]
