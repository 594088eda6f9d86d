"""Capture scans of motion families the generic ADT does not contain, registered as the
pipeline does it (issue 17): a hinge jaw about a random pivot and axis, its angle a power
law of the amplitude; a lip corner moved along a curved path, its progress a power law of
the amplitude; posed noisy range scans (tests/helpers/capture_families.py).

Bounds from bench/capture_registration_study.py over seeds 0-4 (docs/capture_registration.md):
mean displacement error over the face at open_jaw 720 / 1080 without the rigid-part stage
0.48-2.88 / 3.16-3.94 mm, with it and the harmonic blend 0.435-0.595 / 0.609-0.826 mm, with
the blend weight fitted to the scan 0.195-0.230 / 0.276-0.367 mm (seed 2 here: 0.195 /
0.276); scan-to-fit median 0.079-0.086 mm.  The lip corner at stretch_l_cornerlip 120 / 180
over seeds 0-4: 0.118-0.251 / 0.190-0.414 mm (seed 1 here: 0.251 / 0.407), scan-to-fit median 0.075-0.081 mm, the
rigid-part result never kept (gains 0-6 %: a lip corner has no bone).  Each bound is the
worst seed's figure plus 20 %.
"""

import pytest

from helpers.capture_families import hinge_case, lip_corner_case, register_family_case

WORST_MM = {720.0: 0.230, 1080.0: 0.367}
MARGIN = 1.2


@pytest.fixture(scope="module")
def registered():
    return {r["amplitude"]: r for r in register_family_case(hinge_case(2, (720.0, 1080.0)))}


@pytest.mark.parametrize("amplitude", sorted(WORST_MM))
def test_a_hinge_about_another_pivot_is_registered_from_the_capture(registered, amplitude):
    r = registered[amplitude]
    assert r["mean_error_mm"] <= MARGIN * WORST_MM[amplitude], r["mean_error_mm"]
    # the generic family turns the jaw elsewhere: the part put on the scan rigidly is kept
    assert r["rest"]["kept"] == "rested", r["rest"]


@pytest.mark.parametrize("amplitude", sorted(WORST_MM))
def test_the_registered_capture_lies_on_its_scan(registered, amplitude):
    # the bound (0.2 mm); measured 0.09, the scanner's noise is 0.2 mm along the rays
    assert registered[amplitude]["scan_to_fit_median_mm"] <= 0.2


LIP_WORST_MM = {120.0: 0.251, 180.0: 0.414}


@pytest.fixture(scope="module")
def lip_registered():
    # the study's three captures: each capture's pose and noise follow from the ones before it
    return {r["amplitude"]: r for r in register_family_case(lip_corner_case(1))}


@pytest.mark.parametrize("amplitude", sorted(LIP_WORST_MM))
def test_a_lip_corner_on_a_curved_path_is_registered_from_the_capture(lip_registered, amplitude):
    r = lip_registered[amplitude]
    assert r["mean_error_mm"] <= MARGIN * LIP_WORST_MM[amplitude], r["mean_error_mm"]
    # no part of a lip corner is rigid: what the rigid-part stage offers is not kept
    assert r["rest"]["kept"] == "family", r["rest"]
    assert r["scan_to_fit_median_mm"] <= 0.2
