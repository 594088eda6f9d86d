"""A capture scan that reaches beyond the model (a neck below its cut, shoulders, as real
scanners catch them) is measured on the scan the skin covers, so it is not taken for a
misaligned one and left out of the synthesis (``personalize.MAX_SCAN_TO_FIT_MM``).

Before, the scan-to-fit median counted every scan point: an ICT-FaceKit head's neck (~35 %
of its scan) alone read 0.36-1.33 mm on captures that lie on their scans, over the 1 mm at
which a capture is left out (docs/capture_registration.md, "A third family")."""

import numpy as np
import pytest

from adt_synthesis import personalize
from adt_synthesis.prior_family import motion_prior
from adt_synthesis.registration import register_scan
from headmodel import adt as adt_mod
from headmodel.faps import fap_number
from headmodel.generic import generic_dir, generic_regions
from helpers.capture_families import hinge_case
from helpers.torso import with_torso


@pytest.fixture(scope="module")
def registered():
    case = hinge_case(2, (720.0,), n_points=60_000)
    cap = case.captures[0].scan
    wide = with_torso(case, cap)
    regions = generic_regions()
    # as the pipeline registers it: from the open_jaw family of the generic table
    generic = adt_mod.read(generic_dir() / "generic_head.adt")
    prior = motion_prior(generic, fap_number(case.key), case.key, 720.0, case.scene.node("Face").points, case.fapu)

    def reg(scan, prior=prior):
        return register_scan(case.scene, scan, rigid_mask=regions["rigid"], scan_to_model_guess=case.scan_to_model,
                             feature_points=case.feature_points, prior=prior)
    return reg(cap), reg(wide), reg(wide, None)


def test_a_scan_with_shoulders_is_measured_where_the_skin_covers_it(registered):
    alone, wide, _ = registered
    m, m0 = wide.metrics, alone.metrics
    # half the working scan is torso: every point counted, its median is the torso's distance
    # (measured 156 mm), which left the capture out as misaligned
    assert m["scan_to_fit_all_points_mm"]["median"] > personalize.MAX_SCAN_TO_FIT_MM
    assert m["scan_covered_share"] < 0.6 < 0.99 < m0["scan_covered_share"]
    # on the skin it lies on its scan as the capture alone does (0.2 mm noise along the rays;
    # measured 0.093 mm both)
    assert m["scan_to_fit_mm"]["median"] <= 0.2 and m["scan_to_face_mm"]["median"] <= 0.2
    assert abs(m["scan_to_fit_mm"]["median"] - m0["scan_to_fit_mm"]["median"]) < 0.02
    assert personalize._misaligned(wide) is None


def test_scan_far_from_the_face_leaves_the_face_registered_as_it_was(registered):
    # the working cloud's voxel grid used to start at the cloud's lowest corner, so the torso
    # shifted every cell and the face's averages with them: the face's vertices moved 0.47 mm
    # at p95 (the lips 1.4).  Anchored at the origin: 0.011-0.033 mm over hinge seeds 0-2 and
    # 4-6; on seed 3 the family fit's 10 % gain gate flipped (9.6 % against 10.6 %) on the
    # points where neck and torso meet, 0.79 (docs/capture_registration.md)
    alone, wide, _ = registered
    d = np.linalg.norm(alone.points["Face"] - wide.points["Face"], axis=1)
    assert np.percentile(d[generic_regions()["face"]], 95) < 0.1


def test_without_a_family_the_nricp_result_goes_through_the_rest_stage(registered):
    # no motion family: the normal correction from the still neutral misses the open jaw and
    # the NRICP registers it; its residual is per vertex, and the rest stage compared it with
    # per-scan-point distances (a ValueError on every such capture)
    *_, free = registered
    assert free.metrics["registration"] == "nricp" and "rest_on_capture" in free.metrics
    assert free.metrics["scan_to_fit_mm"]["median"] <= 0.2
