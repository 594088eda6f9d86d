"""fitting.scan.cleaning: reading scans in any unit, the head-size check, cleaning, borders."""

import numpy as np
import pytest

from fitting.scan.cleaning import (ScanCloud, boundary_points, check_head_size, clean_scan,
                                   face_coverage, load_scan, working_cloud)
from headmodel.errors import InputError


def _dome(n=40, size=200.0, hole=None):
    """A dome height field (n*n vertices, mm) as points and quads; hole = (cx, cy, r) removed."""
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, n), np.linspace(-size / 2, size / 2, n))
    z = 60.0 * np.exp(-(x ** 2 + y ** 2) / (2 * 60.0 ** 2))
    V = np.c_[x.ravel(), y.ravel(), z.ravel()]
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    Q = np.c_[a, a + 1, a + n + 1, a + n]
    if hole is not None:
        cx, cy, r = hole
        Q = Q[np.hypot(V[Q, 0].mean(1) - cx, V[Q, 1].mean(1) - cy) > r]
    return V, Q


def _write_obj(path, V, Q):
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in V]
    lines += ["f " + " ".join(str(k + 1) for k in q) for q in Q]
    path.write_text("\n".join(lines) + "\n")


def _write_ply_cloud(path, P, C=None):
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    if C is not None:
        pc.colors = o3d.utility.Vector3dVector(C)
    o3d.io.write_point_cloud(str(path), pc)


def test_unit_check_refuses_a_1000x_wrong_unit_and_names_the_likely_unit(tmp_path):
    V, Q = _dome()
    f = tmp_path / "head_in_m.obj"
    _write_obj(f, V / 1000.0, Q)                # metres, declared mm
    with pytest.raises(InputError, match=r"is the unit m\?") as e:
        load_scan(f, "mm")
    assert "head_in_m.obj" in str(e.value) and "0.2 mm tall" in str(e.value)
    f2 = tmp_path / "head_in_mm.obj"
    _write_obj(f2, V, Q)                        # mm, declared m
    with pytest.raises(InputError, match=r"is the unit mm\?"):
        load_scan(f2, "m")
    with pytest.raises(InputError, match="no unit makes it head-sized"):
        check_head_size(V * 1e-7, "mm")


def test_metres_quads_load_as_triangles_in_mm(tmp_path):
    V, Q = _dome()
    f = tmp_path / "quads_m.obj"
    _write_obj(f, V / 1000.0, Q)
    s = load_scan(f, "m")
    assert s.faces is not None and s.faces.shape == (2 * len(Q), 3)
    assert np.isclose(np.ptp(s.points[:, 0]), 200.0, atol=1e-3)
    assert s.unit_mm == 1000.0


def test_coloured_point_cloud_without_normals_gets_outward_normals(tmp_path):
    V, _ = _dome(n=120)
    C = np.tile([[0.9, 0.2, 0.1]], (len(V), 1))
    f = tmp_path / "cloud.ply"
    _write_ply_cloud(f, V, C)
    s = load_scan(f, "mm")
    assert s.faces is None and s.normals is None and s.colors is not None
    w = working_cloud(clean_scan(s, outliers_and_normals=False), 3.0)
    assert w.normals is not None and np.allclose(w.colors, [0.9, 0.2, 0.1], atol=0.01)
    top = np.linalg.norm(w.points[:, :2], axis=1) < 30
    assert np.all(w.normals[top, 2] > 0.8)      # outward: up, away from the dome's centroid


def test_cleaning_drops_duplicates_floating_bits_and_outliers():
    V, _ = _dome(n=120)
    rng = np.random.default_rng(0)
    blob = rng.normal(size=(40, 3)) * 2 + [0, 0, 300]       # a floating piece
    outl = rng.uniform(-100, 100, size=(5, 3)) + [0, 0, 150]
    P = np.vstack([V, V[:500], blob, outl])
    c = clean_scan(ScanCloud(P))
    assert len(c) <= len(V)
    assert c.points[:, 2].max() < 61.0
    assert c.normals is not None and len(c.normals) == len(c)


def test_mesh_components_and_border_of_a_holed_mesh():
    V, Q = _dome(n=60, hole=(30.0, 0.0, 25.0))
    from headmodel.scenegraph import triangulate
    F = triangulate(np.full(len(Q), 4), Q.ravel())
    far = V + [0, 0, 500]                                   # a tiny detached triangle
    P = np.vstack([V, far[:3]])
    F2 = np.vstack([F, [[len(V), len(V) + 1, len(V) + 2]]])
    c = clean_scan(ScanCloud(P, faces=F2))
    assert c.points[:, 2].max() < 61.0
    w = working_cloud(c, 2.0)
    from scipy.spatial import cKDTree
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    u, k = np.unique(E, axis=0, return_counts=True)
    border_v = np.unique(u[k == 1])
    hole_rim = border_v[np.hypot(V[border_v, 0] - 30.0, V[border_v, 1]) < 40]
    _, j = cKDTree(w.points).query(V[hole_rim])
    assert w.boundary[j].mean() > 0.9
    r = np.hypot(w.points[:, 0] - 30.0, w.points[:, 1])
    inner = (r > 40) & (np.abs(w.points[:, :2]).max(axis=1) < 80)
    assert w.boundary[inner].mean() < 0.05


def test_boundary_points_of_a_cloud_hole():
    x, y = np.meshgrid(np.arange(-50, 50.1, 1.0), np.arange(-50, 50.1, 1.0))
    P = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    r = np.hypot(P[:, 0], P[:, 1])
    P = P[r > 10]
    r = r[r > 10]
    N = np.tile([0, 0, 1.0], (len(P), 1))
    b = boundary_points(P, N)
    assert b[r < 10.8].mean() > 0.8
    assert b[(r > 15) & (np.abs(P[:, :2]).max(axis=1) < 45)].mean() < 0.02


def test_face_coverage_counts_face_points_near_inner_scan_points():
    P = np.c_[np.linspace(0, 99, 100), np.zeros(100), np.zeros(100)]
    s = ScanCloud(P, boundary=np.zeros(100, bool))
    face = np.c_[np.linspace(0, 199, 50), np.zeros(50), np.ones(50)]
    assert abs(face_coverage(s, face) - 0.5) < 0.05


def test_working_cloud_drops_stray_returns_even_when_the_scan_has_normals():
    # a scanner's own normals used to skip outlier removal: 5 % stray returns 5-80 mm in
    # front of the surface stayed in the working cloud
    V, _ = _dome(n=200)
    N = np.tile([0.0, 0.0, 1.0], (len(V), 1))
    rng = np.random.default_rng(1)
    k = rng.choice(len(V), len(V) // 20, replace=False)
    S = V[k] + [0.0, 0.0, 1.0] * rng.uniform(5.0, 80.0, len(k))[:, None]
    w = working_cloud(ScanCloud(np.vstack([V, S]), np.vstack([N, N[k]])), 1.5)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(V).query(w.points)
    assert np.sum(d > 3.0) < 0.05 * len(S)
    plain = working_cloud(ScanCloud(V, N), 1.5)
    assert len(w) - np.sum(d > 3.0) > 0.99 * len(plain)   # the surface itself stays


def test_working_cloud_of_a_head_does_not_depend_on_scan_far_from_it():
    # the voxel grid used to start at the cloud's lowest corner: a torso under the head (or a
    # stand, a wall) shifted every cell and moved a capture's lips 1.4 mm at p95
    # (tests/adt_synthesis/test_capture_scan_beyond_model.py)
    V, _ = _dome(n=150)
    N = np.tile([0.0, 0.0, 1.0], (len(V), 1))
    rng = np.random.default_rng(2)
    far = np.c_[rng.uniform(-100, 100, (4000, 2)) + [0.3, -317.7], np.full(4000, -50.0)]
    alone = working_cloud(ScanCloud(V, N), 1.5)
    wide = working_cloud(ScanCloud(np.vstack([V, far]), np.vstack([N, np.tile([0.0, 0.0, 1.0], (len(far), 1))])),
                         1.5)
    near = wide.points[:, 2] > -40.0
    assert near.sum() == len(alone)
    assert np.allclose(np.sort(wide.points[near], axis=0), np.sort(alone.points, axis=0))
