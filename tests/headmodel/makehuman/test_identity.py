"""Random identities: deterministic, generic topology, plausible, eyes rigid and re-centred."""

from __future__ import annotations

import numpy as np
import pytest

from headmodel.makehuman.generic import load_generic
from headmodel.makehuman.identity import make_identity


@pytest.fixture(scope="module")
def g():
    return load_generic()


@pytest.fixture(scope="module")
def two(g):
    return make_identity(np.random.default_rng(11), g), make_identity(np.random.default_rng(12), g)


def test_same_seed_same_person(g, two):
    (a, ia), _ = two
    b, ib = make_identity(np.random.default_rng(11), g)
    for name, ifs in a.meshes().items():
        np.testing.assert_array_equal(ifs.points, b.node(name).points)
    assert ia == ib


def test_keeps_generic_topology_and_names(g, two):
    (a, _), _ = two
    assert set(a.names()) == set(g.scene.names())
    for name, ifs in g.scene.meshes().items():
        t = a.node(name)
        assert t.points.shape == ifs.points.shape
        np.testing.assert_array_equal(t.face_index, ifs.face_index)
        np.testing.assert_array_equal(t.face_sizes, ifs.face_sizes)


def test_identities_differ_plausibly(g, two):
    (a, ia), (b, ib) = two
    fa, fb, f0 = (s.world_points(g.face) for s in (a, b, g.scene))
    assert ia["sliders"] != ib["sliders"] and len(ia["sliders"]) > 3
    d = np.linalg.norm(fa - fb, axis=1)
    assert np.median(d) > 1.0                       # different people
    h = [np.ptp(x[:, 1]) for x in (fa, fb, f0)]
    assert all(0.85 < hh / h[2] < 1.15 for hh in h)  # adult size range


def test_bumps_are_smooth(g, two):
    """The low-frequency layer: neighbouring vertices move almost alike."""
    (a, ia), _ = two
    from headmodel.makehuman.identity import _bump_disp

    P = g.scene.world_points(g.face)
    d = _bump_disp(P, ia["bumps"])
    e = g.scene.node(g.face).triangles()[:, :2]
    step = np.linalg.norm(d[e[:, 0]] - d[e[:, 1]], axis=1) / np.maximum(np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1), 1e-9)
    assert 1.0 <= np.abs(d).max() <= 3 * 3.0 and step.max() < 0.25


def test_eyes_stay_rigid_and_follow_their_socket(g, two):
    (a, ia), _ = two
    for eye in g.eye_meshes:
        P0, P1 = g.scene.world_points(eye), a.world_points(eye)
        np.testing.assert_allclose(P1 - P1.mean(axis=0), P0 - P0.mean(axis=0), atol=1e-9)
    from headmodel.makehuman.deform import center_world

    for eye in g.eye_meshes:                  # the rotation centre moved with the eyeball
        c0 = center_world(g.scene, g.eye_pivots[eye][0])
        shift = a.world_points(eye).mean(axis=0) - g.scene.world_points(eye).mean(axis=0)
        np.testing.assert_allclose(ia["eye_centers"][eye], c0 + shift, atol=1e-9)

    for eye, pivots in g.eye_pivots.items():
        shift = a.world_points(eye).mean(axis=0) - g.scene.world_points(eye).mean(axis=0)
        for t in pivots:
            np.testing.assert_allclose(center_world(a, t), center_world(g.scene, t) + shift, atol=1e-9)
