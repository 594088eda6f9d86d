"""An expression or viseme prior as its own mix of low-level parts (adt_synthesis.prior_components)."""

import numpy as np

from adt_synthesis.prior_components import decompose, components
from adt_synthesis.prior_family import motion_prior
from adt_synthesis.prior_fit import fit_prior
from headmodel.adt import ADT, ParameterTable, fapu_scale
from headmodel.faps import fap_number
from helpers.prior_cases import FAPU, sphere_cap, hinge_motion, noisy_scan, motion_table


def _parts(V):
    """Low-level motions on the cap: (corners: a linear pull up the upper half, jaw: the
    hinge on the lower half, cheek: a forward push on the middle)."""
    w, hinge = hinge_motion(V)
    up = np.clip(V[:, 1] / 40.0, 0.0, 1.0)
    mid = np.exp(-(V[:, 1] / 15.0) ** 2)
    return (lambda a: a * 0.01 * up[:, None] * [0.3, 1.0, 0.0],
            hinge,
            lambda a: a * 0.01 * mid[:, None] * [0.0, 0.2, 1.0])


def _generic(V, recipe, extra=()):
    """A generic ADT with the three parts as low-level tables and 'joy' (FAP 2) as their sum
    at ``recipe`` amplitudes (x (i / 63)) through intensities 21, 42, 63."""
    corner, jaw, cheek = _parts(V)
    names = ["raise_l_cornerlip", "open_jaw", "lift_l_cheek"]
    borders = [[-600, 0, 600], [0, 30, 60, 1080], [0, 900]]
    tables = []
    for name, motion, b in zip(names, (corner, jaw, cheek), borders):
        s = fapu_scale(FAPU, fap_number(name))
        tables.append(ParameterTable(fap_number(name), name, meshes=[motion_table(V, motion, b, s)]))

    def joy(i):
        return sum(m(r * i / 63.0) for m, r in zip((corner, jaw, cheek), recipe))
    tables.append(ParameterTable(2, "joy", meshes=[motion_table(V, joy, [0, 21, 42, 63], 1.0)]))
    return ADT(dict(FAPU), tables + list(extra)), (corner, jaw, cheek)


def test_decompose_recovers_the_parts_of_a_sum_including_an_arc():
    V, _ = sphere_cap(9)
    generic, (corner, jaw, cheek) = _generic(V, (200.0, 300.0, 100.0))
    meshes = [(t.meshes[0], fapu_scale(FAPU, t.fap)) for t in generic.tables[:3]]
    x = decompose(corner(150.0) + jaw(45.0) + cheek(80.0), meshes, len(V))
    assert np.allclose(x, [150.0, 45.0, 80.0], atol=2.0)


def test_an_expression_family_holds_its_parts_from_zero_and_starts_once_from_their_mix():
    V, _ = sphere_cap(9)
    generic, _ = _generic(V, (300.0, 60.0, 150.0))
    prior = motion_prior(generic, 2, "joy", 42.0, V, FAPU, bands=1)
    # the one-way parts without related tables (the jaw, the cheek here) also come wider
    assert prior.names == ["joy", "raise_l_cornerlip", "open_jaw", "lift_l_cheek", "open_jaw_wide",
                           "lift_l_cheek_wide"]
    # the generic pose is the generic joy table itself, the parts at 0
    assert prior.x0.tolist() == [42.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    alone = motion_prior(generic, 2, "joy", 42.0, V, FAPU, related=False, bands=1)
    assert np.allclose(prior.points(), alone.points())
    # the second start: none of joy, the parts that reproduce it
    assert prior.parts[0] == 0.0
    assert np.allclose(prior.parts[1:4], [300.0 * 42 / 63, 60.0 * 42 / 63, 150.0 * 42 / 63], rtol=0.05)
    assert prior.parts[4:].tolist() == [0.0, 0.0]
    # (up to the generic tables' interpolation of the jaw's arc between their borders)
    err = np.linalg.norm(prior.points(prior.parts) - prior.points(), axis=1)
    assert err.max() < 0.05 * np.linalg.norm(prior.points() - V, axis=1).max()
    lo, hi = prior.bounds()
    assert lo[0] == 0.0 and hi[0] == 1.25 * 42.0
    assert np.allclose(lo[1:], 0.0) and np.allclose(hi[1:4], 2.0 * prior.parts[1:4])
    assert np.allclose(hi[4:], hi[2:4])
    # a low-level capture gets no parts
    assert motion_prior(generic, fap_number("open_jaw"), "open_jaw", 300.0, V, FAPU, bands=1).parts is None


def test_a_part_duplicating_the_composite_is_left_out_and_the_rest_only_correct_it():
    V, _ = sphere_cap(9)
    generic, (corner, jaw, _) = _generic(V, (200.0, 300.0, 100.0))
    aa = ParameterTable(1, "aa", meshes=[motion_table(V, lambda i: jaw(300.0 * i / 63) + corner(100.0 * i / 63),
                                                [0, 32, 63], 1.0)])
    generic = ADT(dict(FAPU), generic.tables[:3] + [aa])
    prior = motion_prior(generic, 1, "aa", 63.0, V, FAPU, bands=1)
    # open_jaw moves the vertices the way aa does: no part; the corner corrects aa
    assert prior.names == ["aa", "raise_l_cornerlip"]
    assert prior.parts is None
    lo, hi = prior.bounds()
    assert np.isclose(lo[1], -hi[1]) and 90.0 < hi[1] < 110.0
    assert lo[0] == 0.4 * 63.0


def test_fit_prior_finds_the_persons_own_mix_of_an_expression():
    V, F = sphere_cap(21)
    generic, (corner, jaw, cheek) = _generic(V, (300.0, 60.0, 150.0))
    prior = motion_prior(generic, 2, "joy", 63.0, V, FAPU, bands=1)
    # this person smiles with more corner and cheek and hardly opens the jaw
    truth = V + corner(500.0) + jaw(15.0) + cheek(260.0)
    P, N = noisy_scan(truth, F, noise_mm=0.1)
    x, info = fit_prior(prior, np.eye(4), F, P, N)
    assert info["accepted"]
    err = np.linalg.norm(prior.points(x) - truth, axis=1).mean()
    generic_err = np.linalg.norm(prior.points() - truth, axis=1).mean()
    assert err < 0.3 * generic_err
    assert components(generic, generic.tables[0], generic.tables[0].meshes[0], len(V), 100.0, FAPU) == []
