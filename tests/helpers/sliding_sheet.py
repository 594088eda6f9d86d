"""A gently curved 120 x 120 mm sheet facing +z whose skin slides sideways by a smooth bump
(so the geometry says nothing), scanned by random points carrying a texture: the test bed
of the steps that follow the skin's texture or marks (tests/adt_synthesis/test_texture_flow.py,
test_skin_marks.py)."""

from __future__ import annotations

import numpy as np

from headmodel.surface_distance import point_to_surface

__all__ = ["height", "sheet", "slide", "scan_of", "onto_sheet"]


def height(x, y):
    return 15.0 * np.exp(-(x ** 2 + y ** 2) / (2 * 70.0 ** 2))


def sheet(step: float = 3.0):
    """(V (n, 3), F (m, 3)): the sheet as a grid mesh of ``step`` mm."""
    g = np.arange(-60.0, 60.0 + step / 2, step)
    X, Y = np.meshgrid(g, g)
    V = np.column_stack([X.ravel(), Y.ravel(), height(X.ravel(), Y.ravel())])
    n = len(g)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    F = np.vstack([np.column_stack([a, a + 1, a + n]), np.column_stack([a + 1, a + n + 1, a + n])])
    return V, F


def slide(X: np.ndarray, mm: float) -> np.ndarray:
    """(S, 3) the skin's slide at rest points X: ``mm`` along x at the bump's centre."""
    r2 = (X[:, 0] - 10.0) ** 2 + (X[:, 1] + 5.0) ** 2
    s = np.zeros_like(X)
    s[:, 0] = mm * np.exp(-r2 / (2 * 18.0 ** 2))
    return s


def scan_of(V, F, texture, seed: int, *, n: int = 60_000, slide_mm: float = 0.0):
    """(points (n, 3), colours (n, 3)): random skin points, slid by ``slide_mm`` (0: not at
    all), back on the surface, with 0.1 mm depth noise."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-58.0, 58.0, (n, 2))
    X = np.column_stack([xy, height(xy[:, 0], xy[:, 1])])
    _, _, tri, bary = point_to_surface(X, V, F)
    C = texture(tri, bary)
    if slide_mm:
        X = X + slide(X, slide_mm)
        X[:, 2] = height(X[:, 0], X[:, 1])
    X[:, 2] += rng.normal(0.0, 0.1, n)
    return X, C


def onto_sheet(Y: np.ndarray) -> np.ndarray:
    """Y (n, 3) put back on the sheet (the normal correction of a real registration)."""
    Y = Y.copy()
    Y[:, 2] = height(Y[:, 0], Y[:, 1])
    return Y
