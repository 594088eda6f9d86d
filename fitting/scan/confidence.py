"""How much to trust a scan fit, and the refusal of one that is likely wrong.

Every fit ends with ``fit_confidence(metrics)``: the face's scan-to-fit residual, the face
coverage, the frame search's score and margin (``metrics['scan_frame']``) and the share of
the profile features found, each against the limits below, and a verdict.  Limits come from
the conventions corpus (docs/scan_conventions.md) and the robustness study
(docs/robustness_scan.md): every accepted good fit stayed inside them.  A refused fit raises
:class:`FitRefused` (an InputError carrying the upright scan) so the caller can draw
fit_failed.png (``write_refusal_picture``) instead of writing a model.
"""

from __future__ import annotations

import numpy as np

from headmodel.errors import InputError
from fitting.rigid import invert, transform_points
from fitting.scan.picture import scan_picture

__all__ = ["FitRefused", "LIMITS", "fit_confidence", "check_confidence", "write_refusal_picture"]

# good fits of the robustness study: scan-to-fit median <= 0.9 mm; the Lee Perry-Smith bust
# 0.5; wrong-but-smooth fits 2-6 mm.  Face coverage (share of the face region with scan within
# 6 mm; bench/scan_conventions_study.py, its cropped scans fitted past fit_scan's gate too):
# the two fits off the truth by > 0.5 mm (face median) covered 0.19 (4.8 mm) and 0.27 (1.0 mm);
# all 88 fits covering >= 0.4 were within 0.28 mm (11 cropped ones at 0.41-0.54); the
# uncropped scans - partial ones (front only, +-30-60 degrees, one side, one structured-light
# view) and hair or a cap over the forehead included - covered >= 0.59.  So 0.4: 0.13 above
# the highest poor fit and below every uncropped scan, yet well above the lowest right fit
# (0.23), since the unseen rest of a partial face is the generic's guess, which a smooth
# synthetic identity flatters (docs/scan_conventions.md).
LIMITS = {"scan_to_fit_median_mm": 1.5, "face_coverage_share": 0.4, "frame_score": 0.15}


class FitRefused(InputError):
    """A fit refused as likely wrong; ``upright`` is the fitting.scan.frame.UprightScan (or None)."""

    def __init__(self, message: str, *, upright=None, path=None):
        super().__init__(message, path=path)
        self.upright = upright


def fit_confidence(metrics: dict) -> dict:
    """{'confidence': [0, 1], 'reasons': [...], 'checks': {...}} from a fit's metrics."""
    med = (metrics.get("scan_to_fit_mm") or {}).get("median")
    cover = metrics.get("face_coverage_share")
    frame = metrics.get("scan_frame") or {}
    # feature agreement: how far the rigid ICP had to move the profile features' similarity
    checks = {"scan_to_fit_median_mm": med, "face_coverage_share": cover,
              "frame_score": frame.get("score"), "frame_margin": frame.get("margin"),
              "feature_disagreement_mm": metrics.get("rigid_icp_correction_mm"),
              "feature_disagreement_deg": metrics.get("rigid_icp_correction_deg")}
    reasons = []
    if med is not None and med > LIMITS["scan_to_fit_median_mm"]:
        reasons.append(f"scan-to-fit median {med:.2f} mm (limit {LIMITS['scan_to_fit_median_mm']} mm)")
    if cover is not None and cover < LIMITS["face_coverage_share"]:
        reasons.append(f"face coverage {cover:.0%} (need {LIMITS['face_coverage_share']:.0%})")
    if frame.get("source") == "search" and frame.get("score", 1.0) < LIMITS["frame_score"]:
        reasons.append(f"frame score {frame['score']:.2f} (need {LIMITS['frame_score']})")
    parts = [np.clip(1.0 - (med or 0.0) / LIMITS["scan_to_fit_median_mm"], 0, 1),
             np.clip(((cover if cover is not None else 1.0) - LIMITS["face_coverage_share"])
                     / (1.0 - LIMITS["face_coverage_share"]), 0, 1)]
    if frame.get("source") == "search":
        parts.append(np.clip(frame.get("margin", 0.0) / 0.2, 0, 1))
    return {"confidence": round(float(np.mean(parts)), 3), "reasons": reasons, "checks": checks}


def check_confidence(metrics: dict, *, upright=None, path=None) -> dict:
    """fit_confidence, raising FitRefused with the reasons when any limit is crossed."""
    conf = fit_confidence(metrics)
    if conf["reasons"]:
        frame = (metrics.get("scan_frame") or {}).get("frame", "?")
        raise FitRefused("the fit is likely wrong, refused (" + "; ".join(conf["reasons"]) +
                         f"; frame {frame}): see fit_failed.png, or give scan/landmarks.json",
                         upright=upright, path=path)
    return conf


def write_refusal_picture(path, refused: FitRefused, raw_points=None) -> bool:
    """fit_failed.png for a refusal that carries its upright scan; False when it has none."""

    up = refused.upright
    if up is None:
        return False
    o = up.orientation
    raw = transform_points(invert(up.pre), up.all_points) if raw_points is None else raw_points
    scan_picture(path, raw, up.all_points, up.kept, o.rotation, generic=up.template.G * up.head_size,
                 title="fit refused", lines=(str(refused).split(": ", 1)[-1][:160],
                                             f"frame {o.frame}, unit {o.unit}, score {o.score:.2f}, "
                                             f"margin {o.margin:.2f}"))
    return True
