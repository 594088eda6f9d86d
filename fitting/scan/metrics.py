"""The numbers a finished scan fit reports (``fitting.scan.fit_scan``'s ``metrics.json``)."""

from __future__ import annotations

import numpy as np

from fitting.rigid import transform_points
from headmodel.surface_distance import distance_stats, point_to_surface

__all__ = ["fit_metrics"]


def fit_metrics(clouds, ini, res, A, mesh, cover, report, landmarks_arg, how, scan_to_model):
    """(metrics dict, per-vertex scan colours (V, 3) or None) of a finished fit; clouds: (the
    whole cleaned scan, the working cloud); mesh: (the fitted skin Vfit (V, 3), its triangles F)."""
    full, work = clouds
    Vfit, F = mesh
    from scipy.spatial import cKDTree

    d, _, _, _ = point_to_surface(transform_points(A, ini["Pfull"]), Vfit, F)
    near = d < 5.0
    colors = None
    if work.colors is not None:
        _, j = cKDTree(transform_points(A, ini["Pm"])).query(Vfit)
        colors = work.colors[j]
    T = ini["T_icp"]
    kf, kt = ini["knots"]
    metrics = {
        "scan_to_fit_mm": _stats(distance_stats(d[near])),
        "scan_to_fit_all_points_mm": _stats(distance_stats(d)),
        "scan_points_within_5mm_share": float(near.mean()),
        "fit_to_scan_mm": _stats(distance_stats(res.residual[res.valid])),
        "fit_vertices_with_data_share": float(res.valid.mean()),
        "face_coverage_share": float(cover),
        "similarity_scale": float(ini["scale"]),
        "rigid_icp_correction_deg": float(np.degrees(np.arccos(np.clip((np.trace(T[:3, :3]) - 1) / 2, -1, 1)))),
        "rigid_icp_correction_mm": float(np.linalg.norm(T[:3, 3])),
        "vertical_knots_mm": [[float(a), float(b)] for a, b in zip(kf, kt)],
        "horizontal_wrap_factors": [float(x) for x in ini["wrap"]],
        "feature_points_used": report,
        "landmark_constraints": 0 if landmarks_arg is None else len(landmarks_arg[0]),
        "nricp_nodes": res.info["nodes"],
        "nricp_solves": res.info["solves"],
        "nricp_color_agreement": res.info.get("color_agreement"),
        "carried_meshes": how,
        "scan_points": int(len(full)),
        "working_points": int(len(work)),
        "scan_to_model": scan_to_model.tolist(),
    }
    return metrics, colors


def _stats(s: dict) -> dict:
    return {k: float(v) for k, v in s.items()}
