"""What the project sees in a scan before any fit: unit, frame, head cut, features, coverage.

``inspect_scan`` runs the fit's first stages (``fitting.scan.frame.upright_scan``, the
cleaning and the profile) and returns a JSON-ready summary; ``write_inspection`` also draws
it (``fitting.scan.picture``).  ``headforge inspect SCAN -o inspect.png`` is its command.
"""

from __future__ import annotations

import numpy as np

from fitting.rigid import invert, transform_points
from fitting.scan.cleaning import clean_scan, face_coverage, working_cloud
from fitting.scan.densify import densify_mesh
from fitting.scan.features import profile_features
from fitting.scan.fit_scan import generic_profile_positions, surface_samples, working_skin
from fitting.scan.frame import upright_scan
from fitting.scan.picture import scan_picture
from fitting.scan.profile_reference import reference_profile

__all__ = ["inspect_scan", "write_inspection", "inspection_lines", "scan_frame_picture"]


def inspect_scan(scan, scene, feature_points: dict, landmarks: dict | None = None, *,
                 voxel_mm: float = 1.5) -> tuple[dict, object, dict]:
    """(summary dict, fitting.scan.frame.UprightScan, profile features name -> (3,) upright mm)
    of a loaded ScanCloud.  InputError when no head is found (as the fit would raise)."""

    up = upright_scan(scan, scene, feature_points, landmarks)
    work = working_cloud(densify_mesh(clean_scan(up.scan, outliers_and_normals=False), voxel_mm), voxel_mm)
    summary = {"points": int(len(scan.points)), "mesh": scan.faces is not None,
               "normals_in_file": scan.normals is not None, "colors": scan.colors is not None,
               **up.orientation.report(), "head_size_to_generic": round(up.head_size, 3),
               "head_cut_kept_share": round(up.head_kept, 3)}
    lo, hi = np.percentile(up.scan.points, [0.5, 99.5], axis=0)
    summary["head_extent_mm"] = [round(float(v), 1) for v in hi - lo]
    feats = {}
    try:
        _, _, _, V0, F = working_skin(scene)
        Pg, Ng = surface_samples(V0, F)
        ref = reference_profile(Pg, Ng, generic_profile_positions(scene, feature_points))
        prof = profile_features(work.points, work.normals, ref)
        feats = {k: p for k, (p, c) in prof.features.items() if c >= 0.3}
        summary["profile_features"] = {k: round(float(c), 2) for k, (p, c) in prof.features.items()}
        summary["symmetry_share"] = round(float(prof.symmetry), 3)
    except ValueError as e:
        summary["profile_features"] = {}
        summary["profile_error"] = str(e)
    tpl = up.template
    G = tpl.G[tpl.face] * up.head_size
    summary["coarse_face_coverage_share"] = round(face_coverage(work, G, max_dist_mm=6.0), 3)
    return summary, up, feats


def inspection_lines(summary: dict) -> tuple[str, ...]:
    """A few human lines of an inspection summary (for pictures and the log)."""
    feats = summary.get("profile_features") or {}
    return (f"unit {summary['unit']} ({summary['mm_per_unit']:g} mm per unit), frame {summary['frame']}, "
            f"score {summary['score']:.2f} (runner-up {summary['runner_up_score']:.2f}, "
            f"margin {summary['margin']:.2f}, {summary['source']})",
            f"head cut keeps {summary['head_cut_kept_share']:.0%} of the points, head "
            f"{summary['head_size_to_generic']:.2f} x the generic's, coarse face coverage "
            f"{summary['coarse_face_coverage_share']:.0%}",
            "profile features: " + (", ".join(f"{k} {c:.2f}" for k, c in feats.items()) or
                                    summary.get("profile_error", "none")))


def write_inspection(path, scan, scene, feature_points: dict, landmarks: dict | None = None,
                     *, title: str = "") -> dict:
    """inspect_scan, drawn to ``path`` (PNG); returns the summary."""

    summary, up, feats = inspect_scan(scan, scene, feature_points, landmarks)
    tpl = up.template
    scan_picture(path, scan.points, up.all_points, up.kept, up.orientation.rotation,
                 generic=tpl.G * up.head_size, features=feats, title=title,
                 lines=inspection_lines(summary))
    return summary


def scan_frame_picture(path, up, *, title: str = "", features: dict | None = None) -> None:
    """The picture of a fitting.scan.frame.UprightScan (frame, unit, head cut) to ``path``."""

    o = up.orientation
    raw = transform_points(invert(up.pre), up.all_points)  # the points as loaded
    scan_picture(path, raw, up.all_points, up.kept, o.rotation, generic=up.template.G * up.head_size,
                 features=features, title=title,
                 lines=(f"unit {o.unit} ({o.unit_mm:g} mm per unit), frame {o.frame}, score {o.score:.2f}, "
                        f"margin {o.margin:.2f} ({o.source}); head cut keeps {up.head_kept:.0%}",))
