"""fitting.scan.confidence: every fit's confidence, and a likely-wrong fit refused with a picture."""

import numpy as np
import pytest

from fitting.scan.confidence import LIMITS, FitRefused, check_confidence, fit_confidence, write_refusal_picture

GOOD = {"scan_to_fit_mm": {"median": 0.15}, "face_coverage_share": 0.9,
        "scan_frame": {"source": "search", "score": 0.5, "margin": 0.2, "frame": "up +y, face +z (2 deg off)"}}


def test_a_good_fit_is_confident_and_each_limit_refuses():
    assert fit_confidence(GOOD)["confidence"] > 0.8 and check_confidence(GOOD)["reasons"] == []
    bad = [({"scan_to_fit_mm": {"median": 2.0}}, "scan-to-fit median 2.00 mm"),
           ({"face_coverage_share": 0.3}, "face coverage 30%"),
           ({"scan_frame": {**GOOD["scan_frame"], "score": 0.1}}, "frame score 0.10")]
    for change, why in bad:
        with pytest.raises(FitRefused, match=why):
            check_confidence({**GOOD, **change})
    assert LIMITS["scan_to_fit_median_mm"] >= 1.0     # above every good fit of the corpus


def test_a_refusal_draws_the_scan_and_its_frame(tmp_path):
    from helpers.fit_subjects import generic, subject
    from fitting.scan.cleaning import ScanCloud
    from fitting.scan.frame import upright_scan

    scene, fps, _ = generic()
    _, _, _, P, _, _ = subject(n_points=20000)
    up = upright_scan(ScanCloud(P[:, [2, 0, 1]], None, None, None, None, 1.0, "auto"), scene, fps)
    out = tmp_path / "fit_failed.png"
    assert write_refusal_picture(out, FitRefused("no nose tip", upright=up))
    assert out.stat().st_size > 10000 and not list(tmp_path.glob(".*tmp*"))
    assert not write_refusal_picture(tmp_path / "none.png", FitRefused("unreadable"))
    assert np.isfinite(up.orientation.margin)
