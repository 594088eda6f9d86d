"""A spherical cap with hinge motions, its tables and noisy scans, for the motion-prior tests."""

import numpy as np

from adt_synthesis.intervals import fit_displacements
from adt_synthesis.prior_fit import MotionPrior
from headmodel.adt import MeshTable
from headmodel.geometry import vertex_normals


FAPU = {"ES0": 64.0, "IRISD0": 12.0, "ENS0": 36.0, "MNS0": 20.0, "MW0": 50.0}


def sphere_cap(n=25, radius=60.0):
    """A spherical cap (n*n vertices, normals every way): (V (n*n, 3), F (m, 3))."""
    x, y = np.meshgrid(np.linspace(-40, 40, n), np.linspace(-40, 40, n))
    V = np.stack([x.ravel(), y.ravel(), np.sqrt(radius ** 2 - x.ravel() ** 2 - y.ravel() ** 2)], axis=1)
    F = [[i * n + j, i * n + j + 1, (i + 1) * n + j + 1] for i in range(n - 1) for j in range(n - 1)]
    F += [[i * n + j, (i + 1) * n + j + 1, (i + 1) * n + j] for i in range(n - 1) for j in range(n - 1)]
    return V, np.array(F)


def hinge_motion(V, angle_per_unit=1e-3):
    """A 'jaw': the lower half turns about the x axis through (0, 10, 0), weighted; returns
    the motion at amplitude a (V, 3)."""
    w = np.clip(-V[:, 1] / 40.0, 0.0, 1.0)

    def motion(a):
        th = w * a * angle_per_unit
        v = V - [0.0, 10.0, 0.0]
        c, s = np.cos(th), np.sin(th)
        out = v.copy()
        out[:, 1] = c * v[:, 1] - s * v[:, 2]
        out[:, 2] = s * v[:, 1] + c * v[:, 2]
        return out + [0.0, 10.0, 0.0] - V
    return w, motion


def motion_table(V, motion, borders, scale):
    """A generic-style MeshTable of ``motion`` (amplitude -> (V, 3)) through its borders."""
    amps = [b for b in borders if b != 0]
    D = fit_displacements(np.array(amps, float), np.stack([motion(a) for a in amps]), borders, scale)
    return MeshTable("Face", borders, np.arange(len(V)), D)


def table_family(V):
    w, hinge = hinge_motion(V)
    scale = FAPU["MNS0"] / 1024.0
    own = motion_table(V, hinge, [0, 200, 400, 600], scale)
    glide = motion_table(V, lambda a: a * 0.01 * w[:, None] * [0.0, 0.0, 1.0], [0, 600], scale)
    return MotionPrior(V, [(own.borders, own.vertices, own.displacements, scale),
                           (glide.borders, glide.vertices, glide.displacements, scale)],
                       np.array([400.0, 0.0]), ["open_jaw", "thrust_jaw"])


def noisy_scan(Y, F, noise_mm=0.3, seed=1):
    """Vertices and edge midpoints of the posed cap with normals, depth noise along the
    normals as a scanner has: (P (S, 3), N (S, 3)).  The tests use seed 1;
    bench/threshold_spread.py draws the noise from others for the spread behind their bounds."""
    Nv = vertex_normals(Y, F)
    E = np.unique(np.sort(np.r_[F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1), axis=0)
    P = np.r_[Y, (Y[E[:, 0]] + Y[E[:, 1]]) / 2]
    N = np.r_[Nv, Nv[E[:, 0]] + Nv[E[:, 1]]]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    return P + N * np.random.default_rng(seed).normal(0.0, noise_mm, (len(P), 1)), N
