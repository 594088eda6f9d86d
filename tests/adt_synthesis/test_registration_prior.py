"""The generic motion family fitted to a capture scan (adt_synthesis.prior_fit)."""

import numpy as np
import pytest

from adt_synthesis.intervals import fit_displacements
from adt_synthesis.prior_family import motion_prior
from adt_synthesis.prior_fit import MIN_GAIN, MotionPrior, fit_prior, fit_prior_pose
from headmodel.adt import ADT, MeshTable, ParameterTable
from headmodel.faps import fap_number
from headmodel.geometry import vertex_normals

FAPU = {"ES0": 64.0, "IRISD0": 12.0, "ENS0": 36.0, "MNS0": 20.0, "MW0": 50.0}


def _cap(n=25, radius=60.0):
    """A spherical cap (n*n vertices, normals every way): (V (n*n, 3), F (m, 3))."""
    x, y = np.meshgrid(np.linspace(-40, 40, n), np.linspace(-40, 40, n))
    V = np.stack([x.ravel(), y.ravel(), np.sqrt(radius ** 2 - x.ravel() ** 2 - y.ravel() ** 2)], axis=1)
    F = [[i * n + j, i * n + j + 1, (i + 1) * n + j + 1] for i in range(n - 1) for j in range(n - 1)]
    F += [[i * n + j, (i + 1) * n + j + 1, (i + 1) * n + j] for i in range(n - 1) for j in range(n - 1)]
    return V, np.array(F)


def _hinge(V, angle_per_unit=1e-3):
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


def _table(V, motion, borders, scale):
    """A generic-style MeshTable of ``motion`` (amplitude -> (V, 3)) through its borders."""
    amps = [b for b in borders if b != 0]
    D = fit_displacements(np.array(amps, float), np.stack([motion(a) for a in amps]), borders, scale)
    return MeshTable("Face", borders, np.arange(len(V)), D)


def _family(V):
    w, hinge = _hinge(V)
    scale = FAPU["MNS0"] / 1024.0
    own = _table(V, hinge, [0, 200, 400, 600], scale)
    glide = _table(V, lambda a: a * 0.01 * w[:, None] * [0.0, 0.0, 1.0], [0, 600], scale)
    return MotionPrior(V, [(own.borders, own.vertices, own.displacements, scale),
                           (glide.borders, glide.vertices, glide.displacements, scale)],
                       np.array([400.0, 0.0]), ["open_jaw", "thrust_jaw"])


def _scan(Y, F, noise_mm=0.3):
    """Vertices and edge midpoints of the posed cap with normals, depth noise along the
    normals as a scanner has: (P (S, 3), N (S, 3))."""
    Nv = vertex_normals(Y, F)
    E = np.unique(np.sort(np.r_[F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]], axis=1), axis=0)
    P = np.r_[Y, (Y[E[:, 0]] + Y[E[:, 1]]) / 2]
    N = np.r_[Nv, Nv[E[:, 0]] + Nv[E[:, 1]]]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    return P + N * np.random.default_rng(1).normal(0.0, noise_mm, (len(P), 1)), N


def test_fit_prior_recovers_a_hinge_that_also_glides():
    V, F = _cap()
    prior = _family(V)
    truth = np.array([300.0, 250.0])          # opens less than captured, and glides forward
    P, N = _scan(prior.points(truth), F, noise_mm=0.1)
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    assert info["accepted"]
    assert x == pytest.approx(truth, rel=0.05)
    err = np.linalg.norm(prior.points(x) - prior.points(truth), axis=1).mean()
    start = np.linalg.norm(prior.points() - prior.points(truth), axis=1).mean()
    assert err < 0.1 * start


def test_fit_prior_keeps_the_generic_pose_when_the_fit_gains_little():
    V, F = _cap()
    prior = _family(V)
    P, N = _scan(prior.points(np.array([390.0, 5.0])), F)   # about the generic pose already
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    assert info["score"] > (1.0 - MIN_GAIN) * info["score_start"]
    assert not info["accepted"]
    assert np.array_equal(x, prior.x0)


def test_fit_prior_stays_inside_its_bounds():
    V, F = _cap()
    prior = _family(V)
    lo, hi = prior.bounds()
    assert lo[0] == pytest.approx(0.4 * 400) and hi[0] == pytest.approx(min(600, 1.25 * 400))
    P, N = _scan(prior.points(np.array([1000.0, 0.0])), F)  # far past the captured amplitude
    x, _ = fit_prior(prior, np.eye(4), F, P, N)
    assert lo[0] <= x[0] <= hi[0]


def test_motion_prior_family_takes_other_directions_on_the_same_vertices_only():
    V, F = _cap(9)
    w, hinge = _hinge(V)
    down = lambda a: a * 0.01 * w[:, None] * [0.0, -1.0, 0.2]       # noqa: E731
    s = FAPU["MNS0"] / 1024.0

    def table(name, motion, borders):
        return ParameterTable(fap_number(name), name, meshes=[_table(V, motion, borders, s)])

    generic = ADT(dict(FAPU), [
        table("open_jaw", down, [0, 600]),
        table("thrust_jaw", lambda a: a * 0.01 * w[:, None] * [0.0, 0.0, 1.0], [0, 600]),   # joins
        table("raise_b_midlip", lambda a: 1.1 * down(a), [0, 600]),                         # a twin
        table("close_t_l_eyelid", lambda a: a * 0.01 * (1 - w)[:, None] * [0.0, 0.0, 1.0],  # elsewhere
              [0, 600])])
    prior = motion_prior(generic, fap_number("open_jaw"), "open_jaw", 300.0, V, FAPU, bands=1)
    assert prior.names == ["open_jaw", "thrust_jaw"]
    assert prior.x0.tolist() == [300.0, 0.0]
    alone = motion_prior(generic, fap_number("open_jaw"), "open_jaw", 300.0, V, FAPU, related=False, bands=1)
    assert alone.names == ["open_jaw"]
    assert np.allclose(prior.points(), alone.points())
    assert motion_prior(generic, fap_number("lift_l_cheek"), "lift_l_cheek", 50.0, V, FAPU) is None
    # bands split each member into a partition of unity: at equal amplitudes the same pose
    banded = motion_prior(generic, fap_number("open_jaw"), "open_jaw", 300.0, V, FAPU, bands=3)
    assert banded.names == ["open_jaw"] * 3 + ["thrust_jaw"] * 3 and banded.own == 3
    assert np.allclose(banded.points(), prior.points())
    assert np.allclose(banded.points([300.0] * 3 + [120.0] * 3), prior.points([300.0, 120.0]))
    lo, hi = banded.bounds()
    assert np.all(lo[:3] == 0.4 * 300.0) and np.all(hi[:3] == 1.25 * 300.0)


def _turned(Y, deg, shift):
    """Y (V, 3) turned by ``deg`` about the y axis through the origin and shifted (3,)."""
    a = np.radians(deg)
    R = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    return Y @ R.T + np.asarray(shift, float)


def _bumpy_cap():
    """A cap with bumps (a sphere turned about its centre looks the same: no pose to see)."""
    V, F = _cap()
    V[:, 2] += 3.0 * np.sin(V[:, 0] / 9.0) * np.cos(V[:, 1] / 11.0)
    return V, F


def test_fit_prior_pose_recovers_a_rigid_pose_the_still_regions_got_wrong():
    # the hinge's motion reaches the whole lower half, so an ICP on "still" skin that it
    # touches lands off; here the scan sits ~2 mm / 1 degree from the model's frame
    V, F = _bumpy_cap()
    prior = _family(V)
    truth = np.array([300.0, 250.0])
    Y = prior.points(truth)
    P, N = _scan(_turned(Y, 1.0, [1.0, -0.8, 0.8]), F, noise_mm=0.1)
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P, N, None, x, np.ones(len(V), bool))
    assert pose["accepted"]
    off = np.linalg.norm(_turned(Y, 1.0, [1.0, -0.8, 0.8]) - Y, axis=1).mean()
    got = np.linalg.norm(prior.points(x) @ T[:3, :3].T + T[:3, 3] - _turned(Y, 1.0, [1.0, -0.8, 0.8]), axis=1)
    assert off > 1.4 and got.mean() < 0.1 * off
    assert x == pytest.approx(truth, rel=0.05)


def test_fit_prior_pose_keeps_the_pose_when_it_is_right_and_the_amplitudes_when_told():
    V, F = _bumpy_cap()
    prior = _family(V)
    P, N = _scan(prior.points(np.array([300.0, 250.0])), F, noise_mm=0.1)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P, N, None, np.array([300.0, 250.0]), np.ones(len(V), bool))
    # nothing to correct: the pose stays within the noise's reach
    assert pose["shift_mm"] < 0.15 and pose["turn_deg"] < 0.15
    P2, N2 = _scan(_turned(prior.points(np.array([390.0, 5.0])), 1.0, [1.0, 0.0, 0.0]), F, noise_mm=0.1)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P2, N2, None, prior.x0,
                                np.ones(len(V), bool), amplitudes=False)
    assert pose["accepted"] and np.array_equal(x, prior.x0)
    assert T[:3, 3] == pytest.approx([1.0, 0.0, 0.0], abs=0.2)
