"""A flat grid, a smooth deformation of it and a dense target scan, for the non-rigid ICP tests."""

import numpy as np

from fitting.scan.cleaning import boundary_points


def flat_grid(n=41, size=120.0):
    """A face-sized dome as a triangle mesh: V (n*n, 3) mm, F (2(n-1)^2, 3)."""
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
    z = 40.0 * np.exp(-(x ** 2 + y ** 2) / (2 * 45.0 ** 2)) + 12 * np.exp(-(x ** 2 + (y - 5) ** 2) / 120)
    V = np.c_[x.ravel(), y.ravel(), z.ravel()]
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    F = np.vstack([np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]])
    return V, F.astype(np.int64)


def bump_deform(V):
    """Smooth non-affine change: anisotropic scale and a low bump field (mm)."""
    W = V * [1.04, 0.97, 1.05]
    W[:, 2] += 2.5 * np.sin(V[:, 0] / 25.0) * np.cos(V[:, 1] / 30.0)
    W[:, 0] += 1.0 * np.sin(V[:, 1] / 40.0)
    return W


def dense_target(V_true, F, step=1.0, hole=None, seed=0):
    """Points sampled densely (about one per step^2 mm^2) on the true surface, with normals,
    and a circular hole (centre (2,), radius) cut out; border flags from the cloud itself."""
    from headmodel.geometry import face_normals, triangle_areas
    rng = np.random.default_rng(seed)
    A = triangle_areas(V_true, F)
    n = int(A.sum() / step ** 2)
    tri = rng.choice(len(F), n, p=A / A.sum())
    u, v = rng.random((2, n))
    f = u + v > 1
    u[f], v[f] = 1 - u[f], 1 - v[f]
    a, b, c = (V_true[F[tri, k]] for k in range(3))
    P = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    N = face_normals(V_true, F)[tri]
    N *= np.sign(N[:, 2:3])
    if hole is not None:
        keep = np.hypot(P[:, 0] - hole[0][0], P[:, 1] - hole[0][1]) > hole[1]
        P, N = P[keep], N[keep]
    return P, N, boundary_points(P, N)
