"""Coloured capture scans: the texture-flow step (adt_synthesis.texture_flow) finds the skin
sliding along the surface that geometry cannot place, and leaves skin without texture alone.

The lip-corner family (tests/helpers/capture_families.py) with a freckled skin texture that
moves with the skin (tests/helpers/skin_textures.py); bounds from
``bench/capture_registration_study.py --family lip --seeds 0-4 --texture freckled`` and
``--texture plain`` (docs/capture_registration.md, "Textured captures").  At
stretch_l_cornerlip 180 over seeds 0-4 the moving skin's error with the step is RATIO_WORST
of its error without it at worst (seed 2 here, not used to choose the step's settings); the
face's mean error WORST_MM at worst.  Each bound is the worst seed's figure plus 20 %.  With
a plain texture no round is kept on any of the 15 captures.
"""

import pytest

from helpers.capture_families import lip_corner_case, register_family_case

RATIO_WORST = 0.463
WORST_MM = 0.245
MARGIN = 1.2
SEED = 2


def _at_180(texture: str):
    """The study's seed-2 case (its three captures drawn as there), registered at 180 only."""
    case = lip_corner_case(SEED, (60.0, 120.0, 180.0), texture=texture)
    case.captures = case.captures[-1:]
    return case


@pytest.fixture(scope="module")
def freckled():
    case = _at_180("freckled")
    with_flow = register_family_case(case, neutral_texture=case.neutral_scan)[0]
    without = register_family_case(case, neutral_texture=case.neutral_scan, texture_flow=None)[0]
    return with_flow, without


def test_the_texture_finds_the_lip_corner_the_geometry_cannot(freckled):
    with_flow, without = freckled
    assert with_flow["texture_flow"]["rounds_kept"] >= 1
    ratio = with_flow["moving_mean_error_mm"] / without["moving_mean_error_mm"]
    assert ratio <= MARGIN * RATIO_WORST, (with_flow["moving_mean_error_mm"], without["moving_mean_error_mm"])
    assert with_flow["mean_error_mm"] <= MARGIN * WORST_MM


def test_the_slid_skin_still_lies_on_its_scan(freckled):
    assert freckled[0]["scan_to_fit_median_mm"] <= 0.2        # the bound; measured 0.08


def test_a_plain_skin_is_left_to_the_geometry():
    case = _at_180("plain")
    r = register_family_case(case, neutral_texture=case.neutral_scan)[0]
    assert r["texture_flow"]["rounds_kept"] == 0
    assert r["texture_flow"]["trusted_share"] < 0.1           # measured 0.02 on every capture
