"""An ICT-FaceKit jaw opening transferred onto a synthetic head, captured as posed noisy scans
and registered as the pipeline does it (issue 17: "ICT-FaceKit's expressions ... transferred
onto your synthetic heads", helpers.ict_family.ict_transfer_case).  Unlike the ICT identity
family the neutral is exact (the synthetic head has the generic topology), so the
registration's own scan-to-fit median is the capture's and is asserted too.

Bounds from ``bench/capture_registration_study.py --family ict-jaw --seeds 0-4`` (24 Dec
2026, each lip read on its own lip and the neutral fit reading the mouth's slit,
docs/capture_registration.md, "A fourth family"), each the worst seed's figure plus 20 %.
Seeds 0-4: mean error 0.372-0.832 / 0.957-1.440 / 1.483-1.975 mm at open_jaw 360 / 720 /
1080 (seed 1: 0.623 / 1.137 / 1.483), scan-to-fit median 0.104-0.153 mm (seed 1:
0.113-0.139).
The mean error is over the issue's 0.5 mm from 720 on: this records where the registration
stands on a motion the project did not make, so that it does not get worse.
"""

import numpy as np
import pytest

from adt_synthesis.texture_flow import TextureFlowOptions
from headmodel.generic import load_generic_head
from helpers.capture_families import register_family_case
from helpers.corpora import corpus_file
from helpers.ict_family import ICT_FILE, ict_transfer_case, load_ict
from helpers.lip_sides import mesh_sides, slit_rims

SEED = 1
MARGIN = 1.2
WORST_MEAN_MM = {360.0: 0.832, 720.0: 1.440, 1080.0: 1.975}
WORST_SCAN_TO_FIT_MM = 0.153
OPEN_MOUTH_MM = 5.0     # a third of the 18-22 mm the inner lips part at 1080 on seeds 0 and 1


@pytest.fixture(scope="module")
def case():
    ict = load_ict(corpus_file(*ICT_FILE))      # skips, saying where it looked, without the corpus
    return ict_transfer_case(SEED, ict, key="open_jaw")


@pytest.fixture(scope="module")
def registered(case):
    return {r["amplitude"]: r for r in register_family_case(case)}


def _slit_sheet(n: int = 21, gap: float = 0.05):
    """A 20 x 20 mm sheet cut along y = 0 from x = 5 to 15 (a mouth: its rims gap mm apart,
    joined at the corners), the lower rim's vertices separate from the upper's."""
    xs = np.linspace(0.0, 20.0, n)
    ys = np.concatenate([np.linspace(-10.0, -gap / 2, n // 2 + 1), np.linspace(gap / 2, 10.0, n // 2 + 1)])
    X, Y = np.meshgrid(xs, ys)
    V = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    rows, cols = len(ys), len(xs)
    F = []
    for r in range(rows - 1):
        for c in range(cols - 1):
            if r == n // 2 and 5.0 <= xs[c] < 15.0:
                continue                                  # the slit: no faces across it
            a, b, d, e = r * cols + c, r * cols + c + 1, (r + 1) * cols + c, (r + 1) * cols + c + 1
            F += [[a, b, e], [a, e, d]]
    return V, np.array(F)


def test_a_lip_vertex_is_told_from_the_other_lip_by_the_surface():
    V, F = _slit_sheet()
    upper, lower = slit_rims(V, F, np.array([10.0, 0.0, 0.0]))
    assert V[upper, 1] > 0 > V[lower, 1] and abs(V[upper, 0] - 10.0) <= 1.0
    side = mesh_sides(V, F, upper, lower)
    mid = (np.abs(V[:, 0] - 10.0) <= 3.0) & (np.abs(V[:, 1]) <= 4.0)     # both rims 0.05 mm apart
    assert np.all(side[mid & (V[:, 1] > 0)] == 1) and np.all(side[mid & (V[:, 1] < 0)] == -1)


def test_a_transferred_jaw_opening_opens_the_mouth(case):
    # ICT's jawOpen opens the mouth (its midline below the slit moves ~23 mm at 1080, above
    # it ~1.3): the lower inner lip must leave the upper, as a closest point across the shut
    # mouth did not (0.0-1.5 mm apart before the lips were read each on its own)
    _, fps = load_generic_head()
    top = max(case.captures, key=lambda c: c.amplitude)
    d = top.true_displacement
    gap = d[fps["2.2"].vertex, 1] - d[fps["2.3"].vertex, 1]
    assert gap > OPEN_MOUTH_MM, gap


@pytest.mark.parametrize("amplitude", sorted(WORST_MEAN_MM))
def test_a_transferred_ict_jaw_opening_is_registered_within_the_measured_spread(registered, amplitude):
    row = registered[amplitude]
    assert row["mean_error_mm"] <= MARGIN * WORST_MEAN_MM[amplitude], row["mean_error_mm"]


@pytest.mark.parametrize("amplitude", sorted(WORST_MEAN_MM))
def test_a_transferred_ict_jaw_opening_lies_on_its_capture(registered, amplitude):
    row = registered[amplitude]
    assert row["scan_to_fit_median_mm"] <= min(0.2, MARGIN * WORST_SCAN_TO_FIT_MM), row["scan_to_fit_median_mm"]


# With a freckled skin (tests/helpers/skin_textures.py) the texture-flow step judges the rest
# stage's two candidates after one round of flow each (adt_synthesis.texture_flow, choice_gain):
# ``--family ict-jaw --seeds 0-4 --texture freckled`` (25 Dec 2026) at 1080: 0.618-0.734 mm
# with the choice, 0.738-1.322 with the scan's gate alone; seed 2 the worst with it, 1.322
# without (docs/capture_registration.md, "Which candidate the texture keeps").
TEXTURED_SEED = 2
WORST_TEXTURED_1080_MM = 0.734


@pytest.fixture(scope="module")
def textured_1080():
    ict = load_ict(corpus_file(*ICT_FILE))
    case = ict_transfer_case(TEXTURED_SEED, ict, key="open_jaw", texture="freckled")
    case.captures = [c for c in case.captures if c.amplitude == 1080.0]
    judged = register_family_case(case, neutral_texture=case.neutral_scan)[0]
    alone = register_family_case(case, neutral_texture=case.neutral_scan,
                                 texture_flow=TextureFlowOptions(choice_gain=None))[0]
    return judged, alone


def test_the_texture_keeps_the_candidate_the_capture_shows(textured_1080):
    judged, alone = textured_1080
    assert judged["rest"].get("by_texture") and judged["texture_flow"]["choice"]["switched"]
    assert judged["mean_error_mm"] <= MARGIN * WORST_TEXTURED_1080_MM, judged["mean_error_mm"]
    # the scan's gate alone keeps the other, which the bound would refuse
    assert alone["mean_error_mm"] > MARGIN * WORST_TEXTURED_1080_MM, alone["mean_error_mm"]
