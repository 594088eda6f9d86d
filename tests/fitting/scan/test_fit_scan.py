"""fitting.scan.fit_scan end to end on synthetic scans of the generic head, smoothly deformed.

Scan quirks: metres, no normals, a coloured point cloud, a large hole over one cheek, pose,
the top of the head missing.  (Meshes, landmarks and refusals: test_fitting_fit_scan_quirks.)
"""

import numpy as np

from helpers.fit_subjects import cheek, generic, subject, truth_in_model
from fitting.scan.fit_scan import fit_neutral_to_scan
from fitting.scan.cleaning import ScanCloud, load_scan
from headmodel.surface_distance import point_to_surface


def _write_ply(path, P, C):
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    pc.colors = o3d.utility.Vector3dVector(C)
    o3d.io.write_point_cloud(str(path), pc)


def test_fits_a_posed_coloured_cloud_in_metres_with_a_cheek_hole(tmp_path):
    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject(pose_deg=(5.0, 12.0, 3.0))
    hole = np.linalg.norm(P - (pose[:3, :3] @ cheek(Vt) + pose[:3, 3]), axis=1) > 22.0
    f = tmp_path / "neutral.ply"
    _write_ply(f, P[hole] / 1000.0, C[hole])
    res = fit_neutral_to_scan(scene, fps, load_scan(f, "m"), face_mask=regions["face"])
    m = res.metrics
    # bounds against the spread over five subjects and scans (docs/thresholds_fitting.md,
    # bench/threshold_spread.py scan_cheek): scan-to-fit 0.16-0.18 / p95 0.57-0.71, face
    # 0.07-0.09 / p95 0.35-0.76, over the hole p95 0.43-1.14, eye pivot 0.10-0.30 mm; a fit
    # placed a feature off or pulled into the hole is millimetres off
    assert set(res.scene.meshes()) == set(scene.meshes())
    for name, ifs in scene.meshes().items():
        assert res.scene.node(name).points.shape == ifs.points.shape
    assert m["scan_to_fit_mm"]["median"] < 0.3 and m["scan_to_fit_mm"]["p95"] < 1.2
    assert m["feature_points_used"]["9.3"]["source"] == "profile"
    assert set(m["stage_seconds"]) >= {"clean_s", "profile_s", "initial_scaling_s", "nricp_s"}
    assert set(m["fapu_mm"]) == {"IRISD0", "ES0", "ENS0", "MNS0", "MW0"}
    truth = truth_in_model(res, pose, Vt, 1000.0)
    Vf = res.scene.world_points("Face")
    face = regions["face"]
    d = point_to_surface(Vf[face], truth, F)[0]
    assert np.median(d) < 0.3 and np.percentile(d, 95) < 2.0
    # over the hole: no data, the fit follows its neighbours and stays near the truth
    over = np.linalg.norm(Vt - cheek(Vt), axis=1) < 15.0
    assert np.percentile(point_to_surface(Vf[over], truth, F)[0], 95) < 1.5
    assert res.vertex_colors is not None and res.vertex_colors.shape == (len(Vf), 3)
    assert np.allclose(res.scan_to_model[3], [0, 0, 0, 1])
    # eyes moved rigidly (still round), their pivots moved with them
    eye, e0 = res.scene.world_points("LeftEye"), scene.world_points("LeftEye")
    r, r0 = np.linalg.norm(eye - eye.mean(0), axis=1), np.linalg.norm(e0 - e0.mean(0), axis=1)
    assert np.allclose(r / r.mean(), r0 / r0.mean(), atol=1e-6)
    c0 = scene.node("LeftEyeX").center - e0.mean(0)
    assert np.linalg.norm(res.scene.node("LeftEyeX").center - eye.mean(0) - c0) < 1.5


def test_a_scan_missing_the_top_of_the_head_still_fits_the_face():
    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject()
    keep = P[:, 1] < np.percentile(Vt[:, 1], 80)
    res = fit_neutral_to_scan(scene, fps, ScanCloud(P[keep], None, C[keep]), face_mask=regions["face"])
    # five subjects and scans: 0.14-0.16 mm, the top's extent 1.005-1.041 of the generic's
    # (docs/thresholds_fitting.md)
    assert res.metrics["scan_to_fit_mm"]["median"] < 0.3
    Vf = res.scene.world_points("Face")
    top = V0[:, 1] > np.percentile(V0[:, 1], 95)
    # unseen: the top follows the generic shape smoothly (no collapse, no spike)
    assert np.all(np.isfinite(Vf))
    assert np.ptp(Vf[top], axis=0).max() < 1.3 * np.ptp(V0[top], axis=0).max()
