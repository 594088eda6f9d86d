"""fitting.scan.fit_scan on a triangulated range mesh, with landmarks.json, and its refusals."""

import numpy as np
import pytest

from helpers.fit_subjects import generic, subject, truth_in_model
from fitting.scan.fit_scan import fit_neutral_to_scan
from fitting.rigid import transform_points
from fitting.scan.cleaning import ScanCloud, load_scan
from headmodel.errors import InputError
from headmodel.feature_points import feature_point_positions


def test_a_triangulated_range_mesh_in_cm_with_landmarks(tmp_path):
    import open3d as o3d
    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject(n_points=20_000)
    front = (Vt[F].mean(axis=1)[:, 2] > Vt[:, 2].max() - 110.0)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector((Vt @ pose[:3, :3].T + pose[:3, 3]) / 10.0),
                                     o3d.utility.Vector3iVector(F[front]))
    mesh.remove_unreferenced_vertices()
    f = tmp_path / "range_mesh.ply"
    o3d.io.write_triangle_mesh(str(f), mesh)
    scan = load_scan(f, "cm")
    assert scan.faces is not None
    true_fp = feature_point_positions(scene, fps)   # generic points, deformed like the truth
    from _synthetic_scan import smooth_deformation
    labels = [k for k in ("9.3", "2.2", "8.3", "8.4", "3.5", "3.6", "2.1", "9.15") if k in true_fp]
    lm_model = smooth_deformation(np.vstack([V0, [true_fp[k] for k in labels]]), seed=2,
                                  amplitude_mm=3.0)[len(V0):]
    landmarks = {k: transform_points(pose, p[None])[0] / 10.0 for k, p in zip(labels, lm_model)}
    res = fit_neutral_to_scan(scene, fps, scan, landmarks, face_mask=regions["face"])
    m = res.metrics
    assert all(m["feature_points_used"][k]["source"] == "landmarks.json" for k in labels)
    assert m["scan_to_fit_mm"]["median"] < 0.2
    fitted = feature_point_positions(res.scene, {k: fps[k] for k in labels if fps[k].node == "Face"})
    truth = truth_in_model(res, pose, lm_model, 10.0)
    err = [np.linalg.norm(fitted[k] - truth[labels.index(k)]) for k in fitted]
    # the landmarks are honoured: 0.003-0.010 mm over seeds 1-5; with them ignored the surface
    # alone puts these points 1.0 mm off (seed 2), which the old 1.0 mm bound let pass
    # (docs/thresholds_fitting.md)
    assert np.median(err) < 0.1


def test_refuses_a_scan_that_is_not_a_face():
    scene, fps, _ = generic()
    rng = np.random.default_rng(0)
    d = rng.normal(size=(20000, 3))
    P = 100.0 * d / np.linalg.norm(d, axis=1, keepdims=True) + [0, 30, 60]
    with pytest.raises(InputError, match="face"):
        fit_neutral_to_scan(scene, fps, ScanCloud(P))


def test_refuses_a_scan_that_covers_too_little_of_the_face():
    scene, fps, regions = generic()
    V0, Vt, F, P, pose, C = subject()
    Q = (P - pose[:3, 3]) @ pose[:3, :3]          # back in model axes to cut it
    keep = (Q[:, 1] < np.percentile(Vt[:, 1], 35)) & (Q[:, 0] > -5)
    with pytest.raises(InputError, match="covers only|profile|face"):
        fit_neutral_to_scan(scene, fps, ScanCloud(P[keep]), face_mask=regions["face"])
