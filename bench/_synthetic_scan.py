"""Synthetic range scans of a known surface, for the fitting bench (scanner simulation).

A scan is what several orthographic range cameras around the head see (open3d
RaycastingScene), with depth noise along the rays, optional circular holes and a rigid pose.
"""

from __future__ import annotations

import numpy as np


def _rot(axis, deg):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.radians(deg) * np.asarray(axis, float)).as_matrix()


def range_scan(V, F, *, n_points=200_000, yaw_spread_deg=(-70, 0, 70), noise_mm=0.2,
               holes=(), pose_deg=(0.0, 0.0, 0.0), seed=0, with_colors=False, texture=None):
    """Sample ~n_points from orthographic views of mesh V (n, 3) mm, F (m, 3).

    holes : iterable of (centre (3,), radius mm) removed from the scan.
    pose_deg : (pitch, yaw, roll) applied to the scan about the mesh centroid.
    texture : None, or texture(tri (K,), bary (K, 3)) -> (K, 3) RGB in [0, 1], the colour of
              the skin at each hit (triangle and barycentric coordinates: the colour moves
              with the skin when V is a deformed copy of the mesh texture was made on)
    returns points (N, 3), normals (N, 3), pose (4, 4) mesh -> scan, colors (N, 3) or None
    """
    import open3d as o3d

    rng = np.random.default_rng(seed)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
    c = V.mean(axis=0)
    ext = np.ptp(V, axis=0).max()
    per_view = int(n_points / len(yaw_spread_deg) * 2.6)
    P, N, T, B = [], [], [], []
    for yaw in yaw_spread_deg:
        R = _rot((0, 1, 0), yaw)
        d = R @ np.array([0, 0, -1.0])
        u, v = R @ np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
        s = rng.uniform(-0.6, 0.6, size=(per_view, 2)) * ext
        o = c - d * ext + s[:, :1] * u + s[:, 1:] * v
        rays = np.hstack([o, np.repeat(d[None], per_view, 0)]).astype(np.float32)
        hit = scene.cast_rays(o3d.core.Tensor(rays))
        t = hit["t_hit"].numpy()
        ok = np.isfinite(t)
        nrm = hit["primitive_normals"].numpy()[ok]
        facing = -(nrm @ d)
        keep = facing > 0.25  # grazing rays give no range data
        p = o[ok][keep] + d * (t[ok][keep, None] + rng.normal(0, noise_mm, (keep.sum(), 1)))
        P.append(p)
        N.append(nrm[keep])
        T.append(hit["primitive_ids"].numpy()[ok][keep].astype(np.int64))
        uv = hit["primitive_uvs"].numpy()[ok][keep].astype(np.float64)
        B.append(np.column_stack([1.0 - uv.sum(axis=1), uv]))
    P, N, T, B = np.vstack(P), np.vstack(N), np.concatenate(T), np.vstack(B)
    for centre, radius in holes:
        keep = np.linalg.norm(P - centre, axis=1) > radius
        P, N, T, B = P[keep], N[keep], T[keep], B[keep]
    if len(P) > n_points:
        idx = rng.choice(len(P), n_points, replace=False)
        P, N, T, B = P[idx], N[idx], T[idx], B[idx]
    pose = np.eye(4)
    R = _rot((0, 1, 0), pose_deg[1]) @ _rot((1, 0, 0), pose_deg[0]) @ _rot((0, 0, 1), pose_deg[2])
    pose[:3, :3] = R
    pose[:3, 3] = c - R @ c
    P = P @ R.T + pose[:3, 3]
    N = N @ R.T
    C = None
    if texture is not None:
        C = np.asarray(texture(T, B), np.float64)
    elif with_colors:
        C = np.clip(0.5 + 0.3 * np.sin(P / 7.0), 0, 1)
    return P, N, pose, C


def smooth_deformation(V, *, amplitude_mm=4.0, scale=(1.05, 0.95, 1.03), seed=1, centre=None):
    """A smooth, non-affine change of shape: anisotropic scale plus low-frequency bumps.

    V (n, 3) -> (n, 3); the same function applies to any points (eyes, landmarks, hair) when
    they are given the centre (3,) of the points it was first applied to (default V's mean).
    """
    rng = np.random.default_rng(seed)
    c = V.mean(axis=0) if centre is None else np.asarray(centre, float)
    X = (V - c) * np.asarray(scale)
    k = rng.normal(size=(6, 3)) / 60.0
    ph = rng.uniform(0, 2 * np.pi, 6)
    amp = rng.normal(size=(6, 3)) * amplitude_mm / 3.0
    disp = np.sin((V - c) @ k.T + ph) @ amp
    return X + c + disp
