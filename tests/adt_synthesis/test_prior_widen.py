"""A wider copy of a lone generic table in the capture prior (adt_synthesis.prior_widen)."""

import numpy as np

from adt_synthesis.prior_family import motion_prior
from adt_synthesis.prior_widen import WIDEN_MM, fit_wide, widened
from headmodel.adt import ADT, ParameterTable, fapu_scale
from headmodel.faps import fap_number
from helpers.prior_cases import FAPU, sphere_cap, hinge_motion, noisy_scan, motion_table


def _lift(V, sigma):
    """A lift up and a little forward, a Gaussian patch of ``sigma`` mm: amplitude -> (V, 3)."""
    g = np.exp(-0.5 * (np.linalg.norm(V[:, :2], axis=1) / sigma) ** 2)
    return lambda a: a * 0.01 * g[:, None] * [0.0, 1.0, 0.3]


def _generic(V, sigma=6.0, extra=()):
    s = fapu_scale(FAPU, fap_number("lift_l_cheek"))
    t = motion_table(V, _lift(V, sigma), [0, 900], s)
    keep = np.linalg.norm(t.displacements, axis=(1, 2)) > 1e-6 * np.abs(t.displacements).max()
    t.vertices, t.displacements = t.vertices[keep], t.displacements[keep]
    return ADT(dict(FAPU), [ParameterTable(fap_number("lift_l_cheek"), "lift_l_cheek", meshes=[t])] + list(extra))


def test_widened_spreads_the_motion_beyond_the_patch_with_the_same_largest_motion():
    V, _ = sphere_cap(25)
    m = _generic(V).tables[0].meshes[0]
    vw, Dw = widened(m.borders, m.vertices, m.displacements, V)
    assert set(m.vertices) < set(vw.tolist())
    assert np.isclose(np.linalg.norm(Dw, axis=2).max(), np.linalg.norm(m.displacements, axis=2).max())
    far = np.linalg.norm(V[vw, :2], axis=1) > 6.0 * 3 + 2.5 * WIDEN_MM
    assert not far.any()


def test_a_lone_table_gets_a_wide_family_on_its_captured_side_only():
    V, _ = sphere_cap(25)
    prior = motion_prior(_generic(V), fap_number("lift_l_cheek"), "lift_l_cheek", 100.0, V, FAPU, bands=1)
    assert prior.names == ["lift_l_cheek"] and prior.wide is not None
    assert prior.wide.names == ["lift_l_cheek", "lift_l_cheek_wide"]
    assert prior.wide.x0.tolist() == [100.0, 0.0]
    assert np.allclose(prior.wide.points(), prior.points())
    lo, hi = prior.wide.bounds()
    assert lo[1] == 0.0 and hi[1] == 1800.0
    # a family with related members stays as it is
    w, hinge = hinge_motion(V)
    s = fapu_scale(FAPU, fap_number("open_jaw"))
    jaw = ADT(dict(FAPU), [ParameterTable(fap_number("open_jaw"), "open_jaw", meshes=[motion_table(V, hinge, [0, 600], s)]),
                           ParameterTable(fap_number("thrust_jaw"), "thrust_jaw", meshes=[
                               motion_table(V, lambda a: a * 0.01 * w[:, None] * [0.0, 0.0, 1.0], [0, 600], s)])])
    assert motion_prior(jaw, fap_number("open_jaw"), "open_jaw", 300.0, V, FAPU, bands=1).wide is None


def test_fit_wide_keeps_a_wider_lift_and_not_the_generic_one():
    V, F = sphere_cap(25)
    generic = _generic(V)
    prior = motion_prior(generic, fap_number("lift_l_cheek"), "lift_l_cheek", 150.0, V, FAPU)
    # this person's lift carries a patch three times as wide
    truth = V + _lift(V, 18.0)(150.0)
    P, N = noisy_scan(truth, F, noise_mm=0.05)
    x, info = fit_wide(prior, np.eye(4), F, P, N)
    # ten noise draws: share 1.14-1.20, error 0.22-0.25 of the generic's (docs/thresholds_synthesis.md)
    assert info["accepted"] and info["wide_share"] >= 0.5
    assert (np.linalg.norm(prior.wide.points(x) - truth, axis=1).mean()
            < 0.5 * np.linalg.norm(prior.points() - truth, axis=1).mean())
    # the generic lift itself: the wide copy is not needed
    P, N = noisy_scan(prior.points(), F, noise_mm=0.05)
    _, info = fit_wide(prior, np.eye(4), F, P, N)
    assert not info["accepted"]
