"""A shirt on the synthetic person's shoulders, for photos that show what a person's photos
show below the head: a collar hiding the neck's cut, shoulders wider than the head, a colour
of its own (any hue: a blue shirt, a skin-coloured one).

The shirt is a surface of rings hung below the neck: each ring an ellipse about the neck's
axis, from the collar (just wider than the neck where the generic head's neck ends) out to
the shoulders within a few centimetres and down as the chest.  Nothing in it comes from the
generic head but the neck's cut, found as the lowest vertices of the skin.
"""

from __future__ import annotations

import colorsys

import numpy as np

__all__ = ["shirt_mesh", "shirt_colour", "pressed_behind"]


def shirt_mesh(skin_V: np.ndarray, rng: np.random.Generator, around: int = 96, down: int = 48):
    """(V (N, 3), F (T, 3) int64) a shirt under the neck of ``skin_V`` (n, 3) world mm, y up,
    the face along +z; its shoulder width, depth and slope drawn from ``rng``."""
    V = np.asarray(skin_V, np.float64)
    y0 = float(V[:, 1].min())
    neck = V[V[:, 1] < y0 + 12.0]
    cx, cz = float(neck[:, 0].mean()), float(neck[:, 2].mean())
    rx_n = float(np.percentile(np.abs(neck[:, 0] - cx), 95))
    rz_n = float(np.percentile(np.abs(neck[:, 2] - cz), 95))
    half_width = rng.uniform(170.0, 215.0)           # half the shoulders' width
    half_depth = rng.uniform(95.0, 125.0)
    slope = rng.uniform(45.0, 80.0)                  # mm down from the collar to the shoulders' full width
    top = y0 + rng.uniform(8.0, 18.0)                 # the collar hides the neck's cut
    ys = top - np.concatenate([np.linspace(0.0, slope, down // 2, endpoint=False),
                               np.linspace(slope, slope + 260.0, down - down // 2)])
    t = np.clip((top - ys) / slope, 0.0, 1.0)
    grow = 1.0 - (1.0 - t) ** 2.5                    # out fast below the collar: the shoulders' top
    rx = rx_n + 5.0 + grow * (half_width - rx_n - 5.0)
    rz = rz_n + 5.0 + grow * (half_depth - rz_n - 5.0)
    a = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    # the chest sits a little in front of the neck's axis, the back behind it
    zc = cz - 12.0 * grow
    P = np.stack([cx + rx[:, None] * np.sin(a)[None], np.broadcast_to(ys[:, None], (down, around)),
                  zc[:, None] + rz[:, None] * np.cos(a)[None]], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(down - 1), np.arange(around), indexing="ij")
    a0, a1 = i * around + j, i * around + (j + 1) % around
    b0, b1 = a0 + around, a1 + around
    F = np.concatenate([np.stack([a0, b0, a1], -1).reshape(-1, 3), np.stack([a1, b0, b1], -1).reshape(-1, 3)])
    return P, _outward(P, F, np.array([cx, 0.0, cz]))


def _outward(P: np.ndarray, F: np.ndarray, axis_point: np.ndarray) -> np.ndarray:
    """F wound so that the face normals point away from the vertical axis through axis_point."""
    n = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    out = P[F].mean(axis=1) - axis_point
    out[:, 1] = 0.0
    return F if float(np.sum(n * out)) > 0 else F[:, ::-1].copy()


def shirt_colour(rng: np.random.Generator) -> tuple[float, float, float]:
    """An sRGB shirt colour (as synth.shading takes colours): any hue, pale to dark, grey to
    saturated."""
    h, s, v = rng.uniform(0, 1), rng.uniform(0.0, 0.8), rng.uniform(0.08, 0.85)
    return tuple(float(c) for c in colorsys.hsv_to_rgb(h, s, v))


def pressed_behind(V: np.ndarray, pose: np.ndarray, extent, margin: float = 10.0, reach: float = 25.0) -> np.ndarray:
    """(N, 3) V (N, 3) world mm with the points in front of a board (or through it) pushed
    back behind it: the board stands in front of the chest, and a shirt may not pierce it.

    pose (4, 4) board frame -> world (its +z points away from the cameras, into the person);
    extent (x0, x1, y0, y1) the board's printed area in its frame, mm, grown by ``reach``;
    margin: how far behind the board the cloth stays."""
    inv = np.linalg.inv(pose)
    q = V @ inv[:3, :3].T + inv[:3, 3]
    x0, x1, y0, y1 = extent
    inside = ((q[:, 0] > x0 - reach) & (q[:, 0] < x1 + reach) & (q[:, 1] > y0 - reach) & (q[:, 1] < y1 + reach)
              & (q[:, 2] < margin))
    q[inside, 2] = margin
    return q @ pose[:3, :3].T + pose[:3, 3]
