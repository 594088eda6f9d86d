"""An ICT-FaceKit jaw opening, captured as posed noisy scans and registered as the pipeline does
it (issue 17's third family, tests/helpers/ict_family.py): an ICT identity (seed 2), its
neutral scan fitted by the neutral fit, jawOpen and mouthLowerDown combined nonlinearly in the
open_jaw amplitude; the truth read at each fitted vertex's closest point on the ICT neutral.

Bounds from ``bench/capture_registration_study.py --family ict --seeds 0-4`` (24 Dec 2026,
docs/capture_registration.md, "A third family"), each the worst seed's figure plus 20 %:
- mean displacement error over the face at open_jaw 360 / 720 / 1080: 0.532-0.795 /
  1.088-1.654 / 1.626-2.454 mm over seeds 0-4 (seed 2: 0.684 / 1.088 / 1.832).  Far over the
  issue's 0.5 mm: this records where the registration stands, so that it does not get worse;
- the registered face's median distance to the true capture surface: 0.129-0.161 /
  0.153-0.208 / 0.179-0.232 mm (seed 2: 0.136 / 0.175 / 0.210): the result lies on the
  capture, the error is along the surface.  (The registration's own scan-to-fit median,
  0.39-1.33 mm, counts the ICT neck below the generic Face's cut, ~35 % of the scan, so it is
  not asserted.)
"""

import pytest

from helpers.capture_families import register_family_case
from helpers.corpora import corpus_file
from helpers.ict_family import ICT_FILE, face_to_true_surface, ict_cases, load_ict

SEED = 2
MARGIN = 1.2
WORST_MEAN_MM = {360.0: 0.795, 720.0: 1.654, 1080.0: 2.454}
WORST_SURFACE_MM = {360.0: 0.161, 720.0: 0.208, 1080.0: 0.232}


@pytest.fixture(scope="module")
def registered():
    ict = load_ict(corpus_file(*ICT_FILE))      # skips, saying where it looked, without the corpus
    (case,), fit = ict_cases(SEED, ict, motions=("open_jaw",))
    return {r["amplitude"]: (r, face_to_true_surface(case, fit, r)) for r in register_family_case(case)}


@pytest.mark.parametrize("amplitude", sorted(WORST_MEAN_MM))
def test_an_ict_jaw_opening_is_registered_within_the_measured_spread(registered, amplitude):
    row, surface_mm = registered[amplitude]
    assert row["mean_error_mm"] <= MARGIN * WORST_MEAN_MM[amplitude], row["mean_error_mm"]
    assert surface_mm <= MARGIN * WORST_SURFACE_MM[amplitude], surface_mm
