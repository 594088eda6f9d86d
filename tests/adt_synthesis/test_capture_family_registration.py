"""Capture scans of a motion family the generic ADT does not contain, registered as the
pipeline does it (issue 17): a hinge jaw about a random pivot and axis, its angle a power
law of the amplitude, posed noisy range scans (tests/helpers/capture_families.py).

Bounds from bench/capture_registration_study.py over seeds 0-4 (docs/capture_registration.md):
mean displacement error over the face at open_jaw 720 / 1080 without the rigid-part stage
0.48-2.88 / 3.16-3.94 mm, with it 0.435-0.595 / 0.609-0.826 mm; scan-to-fit median
0.087-0.092 mm.  Each bound is the worst seed's figure plus 20 %.
"""

import pytest

from helpers.capture_families import hinge_case, register_family_case

WORST_MM = {720.0: 0.595, 1080.0: 0.826}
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
