"""An ICT-FaceKit jaw opening transferred onto a synthetic head, captured as posed noisy scans
and registered as the pipeline does it (issue 17: "ICT-FaceKit's expressions ... transferred
onto your synthetic heads", helpers.ict_family.ict_transfer_case).  Unlike the ICT identity
family the neutral is exact (the synthetic head has the generic topology), so the
registration's own scan-to-fit median is the capture's and is asserted too.

Bounds from ``bench/capture_registration_study.py --family ict-jaw --seeds 0-4`` (24 Dec
2026, docs/capture_registration.md, "A fourth family"), each the worst seed's figure plus 20 %.
Seeds 0-4: mean error 0.372-0.866 / 1.127-1.448 / 1.706-2.172 mm at open_jaw 360 / 720 /
1080 (seed 1: 0.632 / 1.229 / 2.172), scan-to-fit median 0.099-0.156 mm (seed 1: 0.118-0.138).
The mean error is over the issue's 0.5 mm from 720 on: this records where the registration
stands on a motion the project did not make, so that it does not get worse.
"""

import pytest

from helpers.capture_families import register_family_case
from helpers.corpora import corpus_file
from helpers.ict_family import ICT_FILE, ict_transfer_case, load_ict

SEED = 1
MARGIN = 1.2
WORST_MEAN_MM = {360.0: 0.866, 720.0: 1.448, 1080.0: 2.172}
WORST_SCAN_TO_FIT_MM = 0.156


@pytest.fixture(scope="module")
def registered():
    ict = load_ict(corpus_file(*ICT_FILE))      # skips, saying where it looked, without the corpus
    case = ict_transfer_case(SEED, ict, key="open_jaw")
    return {r["amplitude"]: r for r in register_family_case(case)}


@pytest.mark.parametrize("amplitude", sorted(WORST_MEAN_MM))
def test_a_transferred_ict_jaw_opening_is_registered_within_the_measured_spread(registered, amplitude):
    row = registered[amplitude]
    assert row["mean_error_mm"] <= MARGIN * WORST_MEAN_MM[amplitude], row["mean_error_mm"]


@pytest.mark.parametrize("amplitude", sorted(WORST_MEAN_MM))
def test_a_transferred_ict_jaw_opening_lies_on_its_capture(registered, amplitude):
    row = registered[amplitude]
    assert row["scan_to_fit_median_mm"] <= min(0.2, MARGIN * WORST_SCAN_TO_FIT_MM), row["scan_to_fit_median_mm"]
