"""The generic motion family fitted to a capture scan (adt_synthesis.prior_fit)."""

import numpy as np
import pytest

from adt_synthesis.prior_family import motion_prior
from adt_synthesis.prior_fit import MIN_GAIN, fit_prior, fit_prior_pose
from headmodel.adt import ADT, ParameterTable
from headmodel.faps import fap_number
from helpers.prior_cases import FAPU, hinge_motion, motion_table, noisy_scan, sphere_cap, table_family


def test_fit_prior_recovers_a_hinge_that_also_glides():
    V, F = sphere_cap()
    prior = table_family(V)
    truth = np.array([300.0, 250.0])          # opens less than captured, and glides forward
    P, N = noisy_scan(prior.points(truth), F, noise_mm=0.1)
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    assert info["accepted"]
    # over 40 noise draws the amplitudes are 0.2-4.5 % off (the start is 33 % and 100 % off),
    # the error 0.1-6.7 % of the start's (docs/thresholds_synthesis.md)
    assert x == pytest.approx(truth, rel=0.06)
    err = np.linalg.norm(prior.points(x) - prior.points(truth), axis=1).mean()
    start = np.linalg.norm(prior.points() - prior.points(truth), axis=1).mean()
    assert err < 0.1 * start


def test_fit_prior_keeps_the_generic_pose_when_the_fit_gains_little():
    V, F = sphere_cap()
    prior = table_family(V)
    P, N = noisy_scan(prior.points(np.array([390.0, 5.0])), F)   # about the generic pose already
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    assert info["score"] > (1.0 - MIN_GAIN) * info["score_start"]
    assert not info["accepted"]
    assert np.array_equal(x, prior.x0)


def test_fit_prior_stays_inside_its_bounds():
    V, F = sphere_cap()
    prior = table_family(V)
    lo, hi = prior.bounds()
    assert lo[0] == pytest.approx(0.4 * 400) and hi[0] == pytest.approx(min(600, 1.25 * 400))
    P, N = noisy_scan(prior.points(np.array([1000.0, 0.0])), F)  # far past the captured amplitude
    x, _ = fit_prior(prior, np.eye(4), F, P, N)
    assert lo[0] <= x[0] <= hi[0]


def test_motion_prior_family_takes_other_directions_on_the_same_vertices_only():
    V, F = sphere_cap(9)
    w, hinge = hinge_motion(V)
    down = lambda a: a * 0.01 * w[:, None] * [0.0, -1.0, 0.2]       # noqa: E731
    s = FAPU["MNS0"] / 1024.0

    def table(name, motion, borders):
        return ParameterTable(fap_number(name), name, meshes=[motion_table(V, motion, borders, s)])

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
    V, F = sphere_cap()
    V[:, 2] += 3.0 * np.sin(V[:, 0] / 9.0) * np.cos(V[:, 1] / 11.0)
    return V, F


def test_fit_prior_pose_recovers_a_rigid_pose_the_still_regions_got_wrong():
    # the hinge's motion reaches the whole lower half, so an ICP on "still" skin that it
    # touches lands off; here the scan sits ~2 mm / 1 degree from the model's frame
    V, F = _bumpy_cap()
    prior = table_family(V)
    truth = np.array([300.0, 250.0])
    Y = prior.points(truth)
    P, N = noisy_scan(_turned(Y, 1.0, [1.0, -0.8, 0.8]), F, noise_mm=0.1)
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P, N, None, x, np.ones(len(V), bool))
    assert pose["accepted"]
    off = np.linalg.norm(_turned(Y, 1.0, [1.0, -0.8, 0.8]) - Y, axis=1).mean()
    got = np.linalg.norm(prior.points(x) @ T[:3, :3].T + T[:3, 3] - _turned(Y, 1.0, [1.0, -0.8, 0.8]), axis=1)
    # 40 noise draws: 1.7-7.7 % of the offset left, amplitudes 0.1-4.6 % off
    assert off > 1.4 and got.mean() < 0.1 * off
    assert x == pytest.approx(truth, rel=0.06)


def test_fit_prior_pose_keeps_the_pose_when_it_is_right_and_the_amplitudes_when_told():
    V, F = _bumpy_cap()
    prior = table_family(V)
    P, N = noisy_scan(prior.points(np.array([300.0, 250.0])), F, noise_mm=0.1)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P, N, None, np.array([300.0, 250.0]), np.ones(len(V), bool))
    # nothing to correct: the pose stays within the noise's reach, 0.01-0.15 mm and
    # 0.01-0.22 degrees over 40 noise draws (the old 0.15 / 0.15 failed one), a fifth of the
    # 1 degree / 1.5 mm correction the test above makes (docs/thresholds_synthesis.md)
    assert pose["shift_mm"] < 0.2 and pose["turn_deg"] < 0.3
    P2, N2 = noisy_scan(_turned(prior.points(np.array([390.0, 5.0])), 1.0, [1.0, 0.0, 0.0]), F, noise_mm=0.1)
    x, T, pose = fit_prior_pose(prior, np.eye(4), F, P2, N2, None, prior.x0,
                                np.ones(len(V), bool), amplitudes=False)
    assert pose["accepted"] and np.array_equal(x, prior.x0)
    assert T[:3, 3] == pytest.approx([1.0, 0.0, 0.0], abs=0.2)
