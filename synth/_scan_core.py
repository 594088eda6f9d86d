"""The scanner's inner loop: pose the head, cast the sensor grid, degrade the returns.

Called by :func:`synth.scanner.scan` with validated arrays; everything here is
vectorized over rays.  Random draws happen in a fixed order (unit, pose, shift, keep draws,
noise, outliers), so a seed fixes the scan.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel.geometry import apply_matrix, axis_angle_matrix
from headmodel.errors import InputError
from subject.manifest import UNIT_MM
from synth import scan_output

__all__ = ["ScanResult", "run", "random_pose", "sensor_rays"]

# Shadow rays start and stop this fraction of their length away from their ends, so a hit
# does not shadow itself through float32 round-off.
_SHADOW_EPS = 1e-4


def run(V, F, s, rng: np.random.Generator, drop: np.ndarray, color_source):
    unit = str(s.unit if s.unit is not None else rng.choice(list(s.unit_choices)))
    pose_mm = random_pose(V, s, rng)
    Vs = apply_matrix(V, pose_mm)
    origins, dirs, grid_shape, cam2 = sensor_rays(Vs, s)
    ray, tri, t, X = _returns(Vs, F, s, rng, drop, origins, dirs, cam2)
    depth, is_outlier = _degrade(t, ray, len(origins), s, rng)
    d = dirs[ray]
    P = origins[ray] + depth[:, None] * d
    colors = scan_output.sample_colors(color_source, F, tri, _hit_bary(X, Vs, F, tri)) if s.colors else None
    faces = None
    if s.output == "mesh":
        faces = scan_output.range_mesh(ray, depth, _grid_spacing(s, t), grid_shape, s.kind == "cylindrical",
                                       s.discontinuity_ratio, P, d)
    normals = scan_output.estimate_normals(P, faces, d, s.normal_knn) if s.normals == "estimate" else None
    scale = 1.0 / UNIT_MM[unit]
    pose = np.diag([scale, scale, scale, 1.0]) @ pose_mm
    return ScanResult(points=P * scale, colors=colors, normals=normals, faces=faces, pose=pose,
                      unit=unit, hit_triangle=tri, is_outlier=is_outlier, grid_index=ray,
                      grid_shape=grid_shape, sensor=d.copy())


def _returns(Vs, F, s, rng, drop, origins, dirs, cam2):
    """The rays that come back: grid index (N,), hit triangle (N,), exact depth (N,) mm and
    noise-free hit point (N, 3), after grazing, label and shadow dropout."""
    scene = _raycasting_scene(Vs, F)
    tri, t = _cast(scene, origins, dirs, Vs, F)
    u_keep = rng.random(len(origins))
    ray = np.flatnonzero(tri >= 0)
    tri, t, d = tri[ray], t[ray], dirs[ray]
    X = origins[ray] + t[:, None] * d
    n = _facing_normals(Vs, F, tri, d)
    keep = u_keep[ray] < _grazing_keep(np.einsum("ij,ij->i", n, -d), s) * (1.0 - drop[tri])
    if s.shadowing:
        sub = np.flatnonzero(keep)
        keep[sub] = _seen_from(scene, X[sub], n[sub], [c[ray[sub]] for c in cam2])
    return ray[keep], tri[keep], t[keep], X[keep]


def _degrade(t, ray, n_rays: int, s, rng) -> tuple[np.ndarray, np.ndarray]:
    """Measured depth (N,) mm: exact depth t plus Gaussian noise along the ray, and a share of
    outliers moved by outlier_offset_mm toward or away from the sensor; is_outlier (N,)."""
    depth = t + (rng.standard_normal(n_rays) * s.noise_mm)[ray]
    is_outlier = np.zeros(len(ray), bool)
    k = int(round(s.outlier_fraction * len(ray)))
    if k:
        pick = rng.choice(len(ray), size=k, replace=False)
        lo, hi = s.outlier_offset_mm
        depth[pick] += rng.uniform(lo, hi, k) * rng.choice([-1.0, 1.0], k)
        is_outlier[pick] = True
    return depth, is_outlier


def random_pose(V, s, rng: np.random.Generator) -> np.ndarray:
    """(4, 4) model mm -> scanner mm: rotate by yaw (y), pitch (x), roll (z) about the head's
    bounding-box centre, each uniform in +-max_pose_deg, then move the centre to a shift
    uniform in +-max_shift_mm per axis."""
    yaw, pitch, roll = np.radians(rng.uniform(-s.max_pose_deg, s.max_pose_deg, 3))
    shift = rng.uniform(-s.max_shift_mm, s.max_shift_mm, 3)
    R = (axis_angle_matrix([0, 1, 0], yaw) @ axis_angle_matrix([1, 0, 0], pitch)
         @ axis_angle_matrix([0, 0, 1], roll))
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = shift - R @ centre
    return M


def sensor_rays(Vs, s):
    """Ray origins (R, 3), unit directions (R, 3), grid (rows, cols), and the second optical
    centres (list of (R, 3)) that must also see a hit for it to be measured."""
    if s.kind == "cylindrical":
        return _cylinder_rays(Vs, s)
    return _camera_rays(Vs, s)


def _cylinder_rays(Vs, s):
    reach = np.hypot(Vs[:, 0], Vs[:, 2]).max()
    if reach >= s.radius_mm:
        raise InputError(f"scanner settings: the head reaches {reach:.0f} mm from the axis, "
                         f"beyond radius_mm = {s.radius_mm:g}")
    top, bottom = Vs[:, 1].max(), Vs[:, 1].min()
    rows = max(1, int(np.ceil((top - bottom) / s.vertical_step_mm)))
    cols = max(3, int(round(360.0 / s.angular_step_deg)))
    y = top - (np.arange(rows) + 0.5) * s.vertical_step_mm
    phi = 2.0 * np.pi * np.arange(cols) / cols
    yy, pp = np.meshgrid(y, phi, indexing="ij")
    yy, pp = yy.ravel(), pp.ravel()
    sin, cos = np.sin(pp), np.cos(pp)
    origins = np.stack([s.radius_mm * sin, yy, s.radius_mm * cos], axis=1)
    dirs = np.stack([-sin, np.zeros_like(sin), -cos], axis=1)
    tangent = np.stack([cos, np.zeros_like(sin), -sin], axis=1)
    b = s.radius_mm * np.tan(np.radians(s.triangulation_deg))
    return origins, dirs, (rows, cols), [origins + b * tangent, origins - b * tangent]


def _camera_rays(Vs, s):
    if Vs[:, 2].max() >= s.distance_mm:
        raise InputError(f"scanner settings: distance_mm = {s.distance_mm:g} puts the camera inside the head")
    w, h = s.image_size
    f = 0.5 * h / np.tan(np.radians(s.fov_deg) / 2)
    jj, ii = np.meshgrid(np.arange(w), np.arange(h))
    d = np.stack([jj.ravel() + 0.5 - w / 2, h / 2 - ii.ravel() - 0.5, np.full(w * h, -f)], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    origins = np.tile([0.0, 0.0, s.distance_mm], (w * h, 1))
    return origins, d, (h, w), [origins + [s.baseline_mm, 0.0, 0.0]]


def _grid_spacing(s, t) -> np.ndarray:
    """(N,) mm between neighbouring rays at each hit (t (N,) mm along the ray)."""
    if s.kind == "cylindrical":
        return np.maximum(s.vertical_step_mm, (s.radius_mm - t) * np.radians(s.angular_step_deg))
    return t * np.tan(np.radians(s.fov_deg) / 2) / (0.5 * s.image_size[1])


def _raycasting_scene(V, F):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
    return scene


def _cast(scene, origins, dirs, V, F) -> tuple[np.ndarray, np.ndarray]:
    """(R,) int64 hit triangle (-1 for a miss) and (R,) float64 distance, re-solved in float64
    against the hit triangle's plane so noise-free returns lie on the surface."""
    import open3d as o3d

    rays = np.hstack([origins, dirs]).astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t = ans["t_hit"].numpy().astype(np.float64)
    tri = np.where(np.isfinite(t), ans["primitive_ids"].numpy().astype(np.int64), -1)
    hit = tri >= 0
    a, b, c = (V[F[tri[hit], k]] for k in range(3))
    nrm = np.cross(b - a, c - a)
    den = np.einsum("ij,ij->i", nrm, dirs[hit])
    ok = np.abs(den) > 1e-12 * np.linalg.norm(nrm, axis=1)
    t_plane = np.einsum("ij,ij->i", nrm, a - origins[hit]) / np.where(ok, den, 1.0)
    t[hit] = np.where(ok, t_plane, t[hit])
    return tri, t


def _facing_normals(V, F, tri, d) -> np.ndarray:
    """(N, 3) unit face normals of the hit triangles, flipped to face the ray's source."""
    a = V[F[tri, 0]]
    n = _unit(np.cross(V[F[tri, 1]] - a, V[F[tri, 2]] - a))
    return np.where((np.einsum("ij,ij->i", n, d) > 0)[:, None], -n, n)


def _unit(x) -> np.ndarray:
    ln = np.linalg.norm(x, axis=1, keepdims=True)
    return np.divide(x, ln, out=np.zeros_like(x), where=ln > 0)


def _grazing_keep(cos_inc, s) -> np.ndarray:
    """(N,) chance a return survives its incidence angle: 1 up to grazing_max - ramp, then
    falling linearly to 0 at grazing_max_deg."""
    inc = np.degrees(np.arccos(np.clip(cos_inc, -1.0, 1.0)))
    return np.clip((s.grazing_max_deg - inc) / s.grazing_ramp_deg, 0.0, 1.0)


def _seen_from(scene, X, n, centres) -> np.ndarray:
    """(N,) bool: X (N, 3) with facing normals n (N, 3) is in front of and unoccluded from at
    least one of the optical centres (each (N, 3))."""
    import open3d as o3d

    seen = np.zeros(len(X), bool)
    for C in centres:
        seg = C - X
        front = np.einsum("ij,ij->i", seg, n) > 0
        rays = np.hstack([X, seg]).astype(np.float32)
        blocked = scene.test_occlusions(o3d.core.Tensor(rays), tnear=_SHADOW_EPS,
                                        tfar=1.0 - _SHADOW_EPS).numpy()
        seen |= front & ~blocked
    return seen


def _hit_bary(X, V, F, tri) -> np.ndarray:
    """(N, 3) barycentric weights of points X (N, 3) lying in triangles tri (N,)."""
    a, b, c = (V[F[tri, k]] for k in range(3))
    v0, v1, v2 = b - a, c - a, X - a
    d00, d01, d11 = (np.einsum("ij,ij->i", p, q) for p, q in ((v0, v0), (v0, v1), (v1, v1)))
    d20, d21 = np.einsum("ij,ij->i", v2, v0), np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    den = np.where(np.abs(den) > 0, den, 1.0)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    return np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, 1.0)


@dataclass
class ScanResult:
    """One simulated scan.

    points      : (N, 3) float64 scan coordinates, in ``unit``
    colors      : (N, 3) float64 in [0, 1], or None
    normals     : (N, 3) float64 unit, or None
    faces       : (K, 3) int64 range-mesh triangles into ``points``, or None for a point cloud
    pose        : (4, 4) float64 taking model mm to scan coordinates in ``unit``; the fitting's
                  ``scan_to_model`` is its inverse
    unit        : 'mm', 'cm', 'm', ... (what subject.toml declares)
    hit_triangle: (N,) int64 the truth triangle each ray hit (outliers: the one it would have hit)
    is_outlier  : (N,) bool
    grid_index  : (N,) int64 flat index of the point's ray in the sensor grid
    grid_shape  : (rows, columns) of the sensor grid
    sensor      : (N, 3) float64 unit direction of each point's ray, in scan coordinates
    """

    points: np.ndarray
    colors: np.ndarray | None
    normals: np.ndarray | None
    faces: np.ndarray | None
    pose: np.ndarray
    unit: str
    hit_triangle: np.ndarray
    is_outlier: np.ndarray
    grid_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    grid_shape: tuple[int, int] = (0, 0)
    sensor: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
