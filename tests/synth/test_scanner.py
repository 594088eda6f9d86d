"""The simulated range scanner, on an ellipsoid 'head' (fast): noise, dropout, shadows,
outliers, pose, unit, determinism, range mesh, colours, PLY output, settings."""

import ast
import inspect

import numpy as np
import pytest

from headmodel.errors import InputError
from headmodel.geometry import apply_matrix, face_normals
from headmodel.surface_distance import point_to_surface, signed_point_to_surface
from synth import _scan_core
from synth import scanner
from synth.scanner import ScannerSettings, scan

FAST = dict(angular_step_deg=1.0, vertical_step_mm=1.5, image_size=(320, 320), normals="none")
STILL = dict(max_pose_deg=0.0, max_shift_mm=0.0, unit="mm", outlier_fraction=0.0)


def _ellipsoid(resolution=40, axes=(80.0, 110.0, 95.0), centre=(0.0, 0.0, 0.0)):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(1.0, resolution)
    V = np.asarray(m.vertices) * np.asarray(axes) + np.asarray(centre)
    return V, np.asarray(m.triangles).astype(np.int64)


HEAD = _ellipsoid()


def _settings(kind, **kw):
    return ScannerSettings(kind=kind, **{**FAST, **kw})


def _incidence_deg(res, V, F):
    """Angle between each point's ray and the true normal of the triangle it hit."""
    n = face_normals(V, F)[res.hit_triangle]
    d = res.sensor @ res.pose[:3, :3] / np.linalg.norm(res.pose[:3, 0])     # back to model axes
    return np.degrees(np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", n, d)), 0, 1)))


@pytest.mark.parametrize("kind", scanner.KINDS)
def test_points_lie_on_the_surface_within_the_noise(kind):
    V, F = HEAD
    exact = scan(V, F, _settings(kind, noise_mm=0.0, **STILL), seed=1)
    assert len(exact.points) > 20000
    assert np.abs(point_to_surface(exact.points, V, F)[0]).max() < 1e-6
    res = scan(V, F, _settings(kind, noise_mm=0.2, **STILL), seed=1)
    sd = signed_point_to_surface(res.points, V, F)[0]
    # noise is along the ray: near normal incidence it is the distance to the surface
    head_on = _incidence_deg(res, V, F) < 25.0
    assert head_on.sum() > 3000
    assert sd[head_on].std() == pytest.approx(0.2, rel=0.2)
    assert abs(sd.mean()) < 0.02
    # overall it is the along-ray sigma scaled by cos(incidence)
    cos = np.cos(np.radians(_incidence_deg(res, V, F)))
    assert (sd / cos).std() == pytest.approx(0.2, rel=0.2)


def test_hair_dropout_removes_hair_hits():
    V, F = HEAD
    labels = np.where(V[F].mean(axis=1)[:, 1] > 50.0, "hair", "skin")
    hair = labels == "hair"
    counts = {}
    for p in (0.0, 0.5, 1.0):
        res = scan(V, F, _settings("cylindrical", hair_dropout=p, **STILL), seed=4, labels=labels)
        counts[p] = int(hair[res.hit_triangle].sum())
        skin = int((~hair[res.hit_triangle]).sum())
    assert counts[1.0] == 0 and counts[0.0] > 2000
    assert counts[0.5] / counts[0.0] == pytest.approx(0.5, abs=0.05)
    assert skin > 10000
    mouth = np.where(V[F].mean(axis=1)[:, 2] > 80.0, "mouth", "skin")
    res = scan(V, F, _settings("structured_light", mouth_dropout=1.0, **STILL), seed=4, labels=mouth)
    assert not (mouth[res.hit_triangle] == "mouth").any()


def test_grazing_returns_are_lost():
    V, F = HEAD
    kw = dict(shadowing=False, **STILL)
    allowed = scan(V, F, _settings("structured_light", grazing_max_deg=90.0, grazing_ramp_deg=1e-6, **kw), seed=2)
    cut = scan(V, F, _settings("structured_light", grazing_max_deg=75.0, grazing_ramp_deg=10.0, **kw), seed=2)
    a, c = _incidence_deg(allowed, V, F), _incidence_deg(cut, V, F)
    assert c.max() <= 75.0 + 1e-6 and a.max() > 85.0
    band = lambda x, lo, hi: int(((x >= lo) & (x < hi)).sum())  # noqa: E731
    assert band(c, 0, 60) == band(a, 0, 60)
    assert band(c, 65, 75) / band(a, 65, 75) == pytest.approx(0.5, abs=0.1)


def test_triangulation_shadow_of_a_front_object():
    # a small ball in front of a big one: the projector's shadow of the ball holds no points
    Vb, Fb = _ellipsoid(30, (90.0, 90.0, 90.0))
    Vs, Fs = _ellipsoid(20, (15.0, 15.0, 15.0), centre=(0.0, 0.0, 140.0))
    V, F = np.vstack([Vb, Vs]), np.vstack([Fb, Fs + len(Vb)])
    back = np.arange(len(F)) < len(Fb)
    s = dict(STILL, noise_mm=0.0, baseline_mm=200.0, grazing_max_deg=89.0)
    lit = scan(V, F, _settings("structured_light", shadowing=True, **s), seed=0)
    dark = scan(V, F, _settings("structured_light", shadowing=False, **s), seed=0)
    assert back[lit.hit_triangle].sum() < back[dark.hit_triangle].sum() - 300
    X = lit.points[back[lit.hit_triangle]]
    projector = np.array([200.0, 0.0, 600.0])              # scanner frame
    ball = apply_matrix(np.array([[0.0, 0.0, 140.0]]), lit.pose)[0]
    seg = projector - X
    t = np.clip(np.einsum("ij,ij->i", ball - X, seg) / np.einsum("ij,ij->i", seg, seg), 0, 1)
    gap = np.linalg.norm(X + t[:, None] * seg - ball, axis=1)
    assert gap.min() > 14.0                      # no kept point sees the projector through the ball


def test_outlier_fraction_and_spread():
    V, F = HEAD
    res = scan(V, F, _settings("cylindrical", outlier_fraction=0.01, max_pose_deg=0, unit="mm"), seed=5)
    n = len(res.points)
    assert res.is_outlier.sum() == round(0.01 * n)
    d = point_to_surface(res.points, apply_matrix(V, res.pose), F)[0]
    assert np.median(d[res.is_outlier]) > 5.0
    assert d[~res.is_outlier].max() < 6 * 0.2


def test_pose_is_bounded_and_maps_truth_to_scan():
    from scipy.spatial.transform import Rotation

    V, F = HEAD
    s = ScannerSettings(max_pose_deg=15.0, max_shift_mm=10.0)
    for seed in range(200):
        M = _scan_core.random_pose(V, s, np.random.default_rng(seed))
        yaw, pitch, roll = Rotation.from_matrix(M[:3, :3]).as_euler("YXZ", degrees=True)
        assert max(abs(yaw), abs(pitch), abs(roll)) <= 15.0 + 1e-9
        centre = 0.5 * (V.min(0) + V.max(0))
        assert np.abs(apply_matrix(centre[None], M)).max() <= 10.0 + 1e-9
    res = scan(V, F, _settings("cylindrical", unit="cm", outlier_fraction=0.0), seed=7)
    R = res.pose[:3, :3] / 0.1
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and not np.allclose(R, np.eye(3))
    # the posed truth passes through the scan points; back through the inverse they sit on the truth
    assert point_to_surface(res.points, apply_matrix(V, res.pose), F)[0].max() < 6 * 0.02
    back = apply_matrix(res.points, np.linalg.inv(res.pose))
    d, _, tri, _ = point_to_surface(back, V, F)
    assert d.max() < 6 * 0.2 and np.mean(tri == res.hit_triangle) > 0.8


def test_unit_scaling_and_random_units():
    V, F = HEAD
    mm = scan(V, F, _settings("structured_light", unit="mm"), seed=3)
    m = scan(V, F, _settings("structured_light", unit="m"), seed=3)
    assert mm.unit == "mm" and m.unit == "m"
    assert np.allclose(m.points * 1000.0, mm.points) and np.allclose(m.pose[:3] * 1000.0, mm.pose[:3])
    drawn = {scan(V, F, _settings("structured_light", image_size=(16, 16)), seed=k).unit for k in range(12)}
    assert drawn == {"mm", "cm", "m"}
    with pytest.raises(InputError, match="units"):
        ScannerSettings(unit="furlong")


@pytest.mark.parametrize("kind", scanner.KINDS)
def test_deterministic_for_a_seed(kind):
    V, F = HEAD
    s = _settings(kind, normals="estimate")
    a = scan(V, F, s, seed=11)
    b = scan(V, F, s, seed=np.random.default_rng(11))
    c = scan(V, F, s, seed=12)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.pose, b.pose)
    assert np.array_equal(a.normals, b.normals)
    assert np.array_equal(a.is_outlier, b.is_outlier) and a.unit == b.unit
    assert len(a.points) != len(c.points) or not np.allclose(a.points, c.points)


@pytest.mark.parametrize("kind", scanner.KINDS)
def test_range_mesh_does_not_bridge_discontinuities(kind):
    Vb, Fb = _ellipsoid(30, (70.0, 100.0, 70.0))
    Vs, Fs = _ellipsoid(20, (20.0, 20.0, 20.0), centre=(0.0, 0.0, 110.0))
    V, F = np.vstack([Vb, Vs]), np.vstack([Fb, Fs + len(Vb)])
    res = scan(V, F, _settings(kind, output="mesh", normals="estimate", **STILL), seed=0)
    f = res.faces
    assert f.dtype == np.int64 and f.min() >= 0 and f.max() < len(res.points) and len(f) > len(res.points)
    part = res.hit_triangle >= len(Fb)
    assert (part[f] == part[f[:, :1]]).all()       # no triangle joins the ball to the body
    n = face_normals(res.points, f)
    assert (np.einsum("ij,ij->i", n, res.sensor[f[:, 0]]) < 0).all()    # facing the sensor
    assert (np.einsum("ij,ij->i", res.normals, res.sensor) <= 0).all()


def test_colours_from_vertex_colours_and_texture():
    V, F = HEAD
    lo, hi = V.min(0), V.max(0)
    vc = (V - lo) / (hi - lo)
    res = scan(V, F, _settings("structured_light", noise_mm=0.0, **STILL), seed=0, vertex_colors=vc)
    assert np.allclose(res.colors, (res.points - lo) / (hi - lo), atol=1e-9)
    # a texture whose red grows with u and green with v, u, v planar in x, y
    uv = np.stack([(V[:, 0] - lo[0]) / (hi[0] - lo[0]), (V[:, 1] - lo[1]) / (hi[1] - lo[1])], 1)
    h, w = 64, 128
    img = np.zeros((h, w, 3))
    img[:, :, 0] = ((np.arange(w) + 0.5) / w)[None, :]
    img[:, :, 1] = (1.0 - (np.arange(h) + 0.5) / h)[:, None]
    res = scan(V, F, _settings("structured_light", noise_mm=0.0, **STILL), seed=0, uv=uv, uv_faces=F, texture=img)
    want = np.stack([(res.points[:, 0] - lo[0]) / (hi[0] - lo[0]), (res.points[:, 1] - lo[1]) / (hi[1] - lo[1])], 1)
    inner = (want > 1.0 / h).all(1) & (want < 1 - 1.0 / h).all(1)
    assert np.abs(res.colors[inner, :2] - want[inner]).max() < 1e-6
    assert scan(V, F, _settings("structured_light"), seed=0).colors is None


def test_estimated_point_normals_face_the_sensor_and_match_the_truth():
    V, F = HEAD
    res = scan(V, F, _settings("cylindrical", normals="estimate", **STILL), seed=0)
    assert np.allclose(np.linalg.norm(res.normals, axis=1), 1.0)
    assert (np.einsum("ij,ij->i", res.normals, res.sensor) <= 0).all()
    true_n = face_normals(V, F)[res.hit_triangle]
    assert np.median(np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", res.normals, true_n), -1, 1)))) < 5.0


@pytest.mark.parametrize("output", ["points", "mesh"])
def test_ply_output_reads_back(tmp_path, output):
    import open3d as o3d

    from synth.scan_output import write_scan

    V, F = HEAD
    res = scan(V, F, _settings("structured_light", output=output, normals="estimate", unit="cm"),
               seed=0, vertex_colors=np.full(V.shape, 0.6))
    path = tmp_path / "scan.ply"
    write_scan(res, path)
    pcd = o3d.io.read_point_cloud(str(path))
    assert np.allclose(np.asarray(pcd.points), res.points, atol=1e-6)
    assert np.allclose(np.asarray(pcd.colors), 153 / 255, atol=1e-6)
    assert np.allclose(np.asarray(pcd.normals), res.normals, atol=1e-6)
    if output == "mesh":
        mesh = o3d.io.read_triangle_mesh(str(path))
        assert np.array_equal(np.asarray(mesh.triangles), res.faces)


def test_every_setting_has_a_default_and_a_docstring():
    tree = ast.parse(inspect.getsource(ScannerSettings))
    body = tree.body[0].body
    fields = [(i, n.target.id) for i, n in enumerate(body) if isinstance(n, ast.AnnAssign)]
    assert len(fields) >= 25
    for i, name in fields:
        assert body[i].value is not None, f"{name} has no default"
        nxt = body[i + 1]
        assert isinstance(nxt, ast.Expr) and isinstance(nxt.value.value, str) and nxt.value.value.strip(), name


@pytest.mark.parametrize("bad", [dict(kind="lidar"), dict(noise_mm=-1), dict(hair_dropout=1.5),
                                 dict(grazing_max_deg=0), dict(output="voxels"), dict(image_size=(1, 4))])
def test_bad_settings_are_refused(bad):
    with pytest.raises(InputError, match="scanner settings"):
        ScannerSettings(**bad)


def test_head_outside_the_scanner_is_refused():
    V, F = _ellipsoid(10, (400.0, 100.0, 100.0))
    with pytest.raises(InputError, match="radius_mm"):
        scan(V, F, ScannerSettings(**FAST), seed=0)
    with pytest.raises(ValueError, match="labels"):
        scan(*HEAD, ScannerSettings(**FAST), labels=["hair"])
