"""The conventions study's harder scans fit (issue 16): worn things over the skin, range meshes
written to a file and read back, and partial front-only scans judged by the coverage limit.

The scans come from the study's own corpus helpers (bench/_scan_corpus, bench/_scan_capture),
so what the study measures is what is tested here.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "bench"))

import _scan_corpus as corpus  # noqa: E402
from _scan_capture import mesh_capture, point_capture  # noqa: E402

from fitting.rigid import transform_points  # noqa: E402
from fitting.scan.confidence import LIMITS, check_confidence  # noqa: E402
from fitting.scan.fit_scan import fit_neutral_to_scan  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from headmodel.surface_distance import point_to_surface  # noqa: E402


def _fit(cap, subject):
    """(metrics, face fit -> truth distances (n,) mm) of a capture fitted and passed by the limits."""
    scene, fps = load_generic_head()
    face = generic_regions()["face"]
    res = fit_neutral_to_scan(scene, fps, cap.scan, face_mask=face)
    check_confidence(res.metrics)
    truth = transform_points(res.scan_to_model @ cap.model_to_file, subject.V)
    d = point_to_surface(res.scene.world_points("Face")[face], truth, subject.F)[0]
    return res.metrics, d


def test_a_capped_bust_in_a_shirt_scanned_as_a_ply_range_mesh_fits(tmp_path):
    bust = next(corpus.bust_subjects(1))
    V, F = corpus.dress(bust, "cap", clothing=True)
    assert len(V) > len(bust.V) + 1000            # the cap and the shirt are there to be seen
    cap = mesh_capture(V, F, "cylindrical 360", np.random.default_rng(5), tmp_path, suffix=".ply", normals=False)
    assert cap.scan.faces is not None and cap.scan.units == "auto"
    m, d = _fit(cap, bust)
    assert m["scan_frame"]["unit"] == cap.info["true_unit"]
    # the cap's rim is 10 mm into the face region's forehead: the face still lands on the skin
    assert np.median(d) < 0.5 and np.percentile(d, 95) < 3.0
    assert m["scan_to_fit_mm"]["median"] < 0.5


def test_a_front_only_partial_scan_is_accepted_with_coverage_above_the_limit():
    head = next(corpus.synthetic_subjects(1, first=7))
    cap = point_capture(head.V, head.F, (-30, 30), np.random.default_rng(3), extras=False, normals=False)
    m, d = _fit(cap, head)
    assert LIMITS["face_coverage_share"] < m["face_coverage_share"] < 0.95   # partial, yet enough
    assert np.median(d) < 0.5
