"""fitting.fit_scan end to end on synthetic scans of a known head (the MakeHuman stand-in).

Scan quirks covered: metres, no normals, a coloured point cloud, a large hole over one
cheek, pose, the top of the head missing; refusals: not a face, too little of the face.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from _mh_head import makehuman_head  # noqa: E402
from _synthetic_scan import range_scan, smooth_deformation  # noqa: E402

from fitting.fit_scan import fit_neutral_to_scan  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from fitting.scan_cleaning import ScanCloud, load_scan  # noqa: E402
from headmodel.errors import InputError  # noqa: E402
from headmodel.surface_distance import point_to_surface  # noqa: E402


@pytest.fixture(scope="module")
def generic():
    return makehuman_head()[0]


def _subject(generic, **scan_kw):
    V0 = generic.world_points("Face")
    F = generic.node("Face").triangles()
    Vt = smooth_deformation(V0, seed=2, amplitude_mm=3.0)
    P, N, pose, C = range_scan(Vt, F, n_points=80_000, seed=3, with_colors=True, **scan_kw)
    return V0, Vt, F, P, pose, C


def _write_ply(path, P, C):
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    pc.colors = o3d.utility.Vector3dVector(C)
    o3d.io.write_point_cloud(str(path), pc)


def test_fits_a_posed_coloured_cloud_in_metres_with_a_cheek_hole(generic, tmp_path):
    V0, Vt, F, P, pose, C = _subject(generic, pose_deg=(5.0, 12.0, 3.0),
                                     holes=[(np.array([45.0, 700.0, 120.0]), 18.0)])
    f = tmp_path / "neutral.ply"
    _write_ply(f, P / 1000.0, C)
    scan = load_scan(f, "m")
    res = fit_neutral_to_scan(generic, {}, scan)
    m = res.metrics
    assert set(res.scene.meshes()) == set(generic.meshes())
    for name, ifs in generic.meshes().items():
        assert res.scene.node(name).points.shape == ifs.points.shape
    assert m["scan_to_fit_mm"]["median"] < 0.35 and m["scan_to_fit_mm"]["p95"] < 1.5
    assert m["feature_points_used"]["9.3"]["source"] == "profile"
    assert set(m["stage_seconds"]) >= {"clean_s", "profile_s", "initial_scaling_s", "nricp_s"}
    # the truth, brought to model coordinates by the fit's own scan_to_model
    truth = transform_points(res.scan_to_model @ np.diag([1e-3, 1e-3, 1e-3, 1.0]) @ pose, Vt)
    Vf = res.scene.world_points("Face")
    face = (V0[:, 2] > V0[:, 2].max() - 75.0) & (V0[:, 1] > 630.0)
    d = point_to_surface(Vf[face], truth, F)[0]
    assert np.median(d) < 0.3 and np.percentile(d, 95) < 3.0
    assert np.allclose(res.scan_to_model[3], [0, 0, 0, 1])
    assert res.vertex_colors is not None and res.vertex_colors.shape == (len(Vf), 3)
    # eyes moved rigidly: still round, and still inside the head
    eye = res.scene.world_points("LeftEye")
    e0 = generic.world_points("LeftEye")
    r, r0 = np.linalg.norm(eye - eye.mean(0), axis=1), np.linalg.norm(e0 - e0.mean(0), axis=1)
    assert np.allclose(r / r.mean(), r0 / r0.mean(), atol=1e-6)


def test_a_scan_missing_the_top_of_the_head_still_fits_the_face(generic):
    V0, Vt, F, P, pose, C = _subject(generic)
    keep = P[:, 1] < 790.0
    res = fit_neutral_to_scan(generic, {}, ScanCloud(P[keep], None, C[keep]))
    assert res.metrics["scan_to_fit_mm"]["median"] < 0.35
    Vf = res.scene.world_points("Face")
    top = V0[:, 1] > 820.0
    # unseen: the top follows the generic shape smoothly, no collapse or spike
    assert np.all(np.isfinite(Vf)) and np.ptp(Vf[top, 1]) < 2 * np.ptp(V0[top, 1]) + 5


def test_refuses_a_scan_that_is_not_a_face(generic):
    rng = np.random.default_rng(0)
    d = rng.normal(size=(20000, 3))
    P = 100.0 * d / np.linalg.norm(d, axis=1, keepdims=True) + [0, 730, 60]
    with pytest.raises(InputError, match="face"):
        fit_neutral_to_scan(generic, {}, ScanCloud(P))


def test_refuses_a_scan_that_covers_too_little_of_the_face(generic):
    V0, Vt, F, P, pose, C = _subject(generic)
    keep = (P[:, 1] < 690.0) & (P[:, 0] > -5)
    with pytest.raises(InputError, match="covers only|profile|face"):
        fit_neutral_to_scan(generic, {}, ScanCloud(P[keep]))
