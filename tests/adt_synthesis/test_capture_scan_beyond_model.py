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
from fitting.rigid import transform_normals, transform_points
from fitting.scan.cleaning import ScanCloud
from headmodel import adt as adt_mod
from headmodel.faps import fap_number
from headmodel.generic import generic_dir, generic_regions
from helpers.capture_families import hinge_case


def _torso(case, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points and normals on the front of an elliptic torso 30-330 mm under the Face's
    lowest vertex, in the model's (world) frame: nothing of the model is there."""
    W = case.scene.world_points("Face")
    centre = W.mean(axis=0)
    a = rng.uniform(-0.45 * np.pi, 0.45 * np.pi, n)
    y = W[:, 1].min() - rng.uniform(30.0, 330.0, n)
    P = np.c_[centre[0] + 170.0 * np.sin(a), y, centre[2] - 40.0 + 110.0 * np.cos(a)]
    N = np.c_[np.sin(a) / 170.0, np.zeros(n), np.cos(a) / 110.0]
    return P, N / np.linalg.norm(N, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def registered():
    case = hinge_case(2, (720.0,), n_points=60_000)
    cap = case.captures[0].scan
    Pt, Nt = _torso(case, 6 * len(cap.points), np.random.default_rng(5))
    to_scan = np.linalg.inv(case.scan_to_model)
    wide = ScanCloud(np.vstack([cap.points, transform_points(to_scan, Pt)]),
                     np.vstack([cap.normals, transform_normals(to_scan, Nt)]))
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


def test_without_a_family_the_nricp_result_goes_through_the_rest_stage(registered):
    # no motion family: the normal correction from the still neutral misses the open jaw and
    # the NRICP registers it; its residual is per vertex, and the rest stage compared it with
    # per-scan-point distances (a ValueError on every such capture)
    *_, free = registered
    assert free.metrics["registration"] == "nricp" and "rest_on_capture" in free.metrics
    assert free.metrics["scan_to_fit_mm"]["median"] <= 0.2
