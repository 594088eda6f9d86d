"""bench/registration_floor.py: the motion prior fitted to the true 3-D motion."""

import sys
from pathlib import Path

import numpy as np

from headmodel.geometry import vertex_normals
from helpers.prior_cases import sphere_cap, table_family

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from registration_floor import prior_floor  # noqa: E402


def test_floor_is_zero_for_a_motion_the_family_makes_and_finds_its_amplitudes():
    V, F = sphere_cap()
    prior = table_family(V)
    true = prior.points(np.array([310.0, 120.0])) - V
    got = prior_floor(prior, true, np.ones(len(V), bool), vertex_normals(V, F), np.eye(3))
    assert got["floor_mm"] < 1e-3 and got["floor_along_surface_mm"] <= got["floor_mm"] + 1e-12
    np.testing.assert_allclose(got["amplitudes"], [310.0, 120.0], atol=0.5)


def test_a_slide_the_family_cannot_make_is_left_along_the_surface():
    V, F = sphere_cap()
    prior = table_family(V)
    N = vertex_normals(V, F)
    slide = np.cross(N, [0.0, 1.0, 0.0]) * 0.5          # 0.5 mm sideways, along the surface
    slide *= (V[:, 1] < 0)[:, None]                       # on the jaw only
    true = prior.points(np.array([300.0, 0.0])) - V + slide
    region = np.ones(len(V), bool)
    got = prior_floor(prior, true, region, N, np.eye(3))
    expected = np.linalg.norm(slide, axis=1).mean()
    assert 0.8 * expected < got["floor_along_surface_mm"] <= got["floor_mm"] <= 1.05 * expected
    assert prior_floor(None, true, region, N, np.eye(3)) is None


def test_the_floor_left_on_plain_skin_is_unseen_by_colour_and_on_a_colour_edge_is_seen():
    V, F = sphere_cap()
    prior = table_family(V)
    N = vertex_normals(V, F)
    slide = np.cross(N, [0.0, 1.0, 0.0]) * 0.5
    true = prior.points(np.array([300.0, 0.0])) - V + slide
    region = np.ones(len(V), bool)
    plain = np.zeros((len(V), 3, 3))
    plain[:, :, 0] = 0.2 * 1e-3 * np.cross(N, [0.0, 1.0, 0.0])   # 0.03 of a level over 0.5 mm
    edge = plain * 1e3                                            # 25 levels over 0.5 mm
    dim = prior_floor(prior, true, region, N, np.eye(3), plain)
    assert dim["unseen_share"] == 1.0
    np.testing.assert_allclose(dim["floor_unseen_by_colour_mm"], dim["floor_along_surface_mm"], rtol=1e-12)
    lit = prior_floor(prior, true, region, N, np.eye(3), edge)
    assert lit["unseen_share"] < 0.2 and lit["floor_unseen_by_colour_mm"] < 0.2 * lit["floor_along_surface_mm"]
    assert "unseen_share" not in prior_floor(prior, true, region, N, np.eye(3))
