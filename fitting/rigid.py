"""Rigid and similarity alignment: Umeyama on landmark pairs, robust ICP on surfaces.

All transforms are (4, 4) float64 matrices acting on column vectors, p' = M[:3, :3] p + M[:3, 3].
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np

__all__ = ["similarity_matrix", "decompose_similarity", "invert", "umeyama", "icp",
           "reflection_matrix", "transform_points", "transform_normals"]


def similarity_matrix(scale: float, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(4, 4) matrix of p' = scale * R p + t; R (3, 3), t (3,)."""
    M = np.eye(4)
    M[:3, :3] = scale * np.asarray(R, dtype=np.float64)
    M[:3, 3] = t
    return M


def decompose_similarity(M: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(scale, R (3, 3), t (3,)) of a similarity (4, 4); R is orthonormal (det may be -1)."""
    A = np.asarray(M, dtype=np.float64)[:3, :3]
    s = float(np.cbrt(abs(np.linalg.det(A))))
    return s, A / s, np.asarray(M, dtype=np.float64)[:3, 3].copy()


def invert(M: np.ndarray) -> np.ndarray:
    """(4, 4) inverse of an affine (4, 4)."""
    M = np.asarray(M, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = np.linalg.inv(M[:3, :3])
    out[:3, 3] = -out[:3, :3] @ M[:3, 3]
    return out


def transform_points(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    """P (N, 3) -> (N, 3) under the affine M (4, 4)."""
    return np.asarray(P, dtype=np.float64) @ M[:3, :3].T + M[:3, 3]


def transform_normals(M: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Unit normals N (N, 3) -> (N, 3) under the affine M (4, 4) (inverse transpose)."""
    out = np.asarray(N, dtype=np.float64) @ np.linalg.inv(M[:3, :3])
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)


def reflection_matrix(normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(4, 4) mirror across the plane through ``point`` (3,) with ``normal`` (3,)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    M = np.eye(4)
    M[:3, :3] -= 2.0 * np.outer(n, n)
    M[:3, 3] = 2.0 * np.dot(n, point) * n
    return M


def umeyama(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None, *,
            with_scale: bool = True) -> np.ndarray:
    """Least-squares similarity (or rigid) (4, 4) taking src (K, 3) onto dst (K, 3).

    weights (K,) >= 0 optional.  Needs K >= 3 points not on one line; a proper rotation
    (det +1) is always returned (Umeyama 1991).
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or len(src) < 3:
        raise ValueError(f"umeyama needs two (K, 3) arrays with K >= 3, got {src.shape}, {dst.shape}")
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    mu_s, mu_d = w @ src, w @ dst
    xs, xd = src - mu_s, dst - mu_d
    cov = (xd * w[:, None]).T @ xs
    U, S, Vt = np.linalg.svd(cov)
    D = np.ones(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2] = -1.0
    R = U @ np.diag(D) @ Vt
    var_s = float(w @ np.einsum("ij,ij->i", xs, xs))
    s = float((S * D).sum() / var_s) if with_scale else 1.0
    return similarity_matrix(s, R, mu_d - s * R @ mu_s)


@contextmanager
def open3d_single_thread():
    """Run a block with open3d on one thread.  Its ICP sums the normal equations over threads
    in whatever order they finish, which moves a rigid pose by ~1e-13 mm from run to run; the
    closest-point decisions of a non-rigid fit after it amplify that to tenths of a millimetre
    (a scan fit's vertices: median 0.04 mm, max 1.3 mm apart between two runs; a capture's
    colour step up to 1.1 mm).  On one thread the results repeat bit for bit, and the rigid
    ICP here (a few thousand points) costs milliseconds more.  ``OMP_NUM_THREADS`` does not
    reach open3d's pool; ``open3d.utility.set_max_threads`` does.  Also a decorator:
    ``@open3d_single_thread()``."""
    import open3d as o3d

    threads = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(1)
    try:
        yield
    finally:
        o3d.utility.set_max_threads(threads)


def icp(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray, *,
        init: np.ndarray | None = None, max_dist: float = 10.0, with_scale: bool = False,
        iterations: int = 30, tukey_k: float | None = None) -> tuple[np.ndarray, float]:
    """Robust ICP taking source (N, 3) onto target (M, 3) with target_normals (M, 3).

    Rigid: open3d point-to-plane with a Tukey kernel (``tukey_k`` mm, default max_dist/3).
    With scale: our own loop of Tukey-weighted Umeyama on point-to-plane-projected closest
    points (open3d's robust kernels exist only for point-to-plane, which has no scale).
    returns (M (4, 4) source -> target, inlier RMSE mm)
    """
    init = np.eye(4) if init is None else np.asarray(init, dtype=np.float64)
    k = max_dist / 3.0 if tukey_k is None else tukey_k
    if not with_scale:
        return _icp_open3d(source, target, target_normals, init, max_dist, iterations, k)
    return _icp_similarity(source, target, target_normals, init, max_dist, iterations, k)


@open3d_single_thread()         # a contextmanager decorates too, entering afresh per call
def _icp_open3d(source, target, normals, init, max_dist, iterations, k):
    import open3d as o3d

    reg = o3d.pipelines.registration
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(source, np.float64)))
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(target, np.float64)))
    tgt.normals = o3d.utility.Vector3dVector(np.asarray(normals, np.float64))
    est = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=k))
    res = reg.registration_icp(src, tgt, max_dist, init, est,
                               reg.ICPConvergenceCriteria(max_iteration=iterations))
    return np.asarray(res.transformation).copy(), float(res.inlier_rmse)


def _icp_similarity(source, target, normals, init, max_dist, iterations, k):
    from scipy.spatial import cKDTree

    tree = cKDTree(target)
    M = init.copy()
    rmse = np.inf
    for _ in range(iterations):
        P = transform_points(M, source)
        d, j = tree.query(P, distance_upper_bound=max_dist)
        ok = np.isfinite(d)
        if ok.sum() < 3:
            break
        n = normals[j[ok]]
        # the closest point on the target's tangent plane, free of its sampling pattern
        r = np.einsum("ij,ij->i", target[j[ok]] - P[ok], n)
        Q = P[ok] + r[:, None] * n
        w = np.clip(1.0 - (r / k) ** 2, 0.0, None) ** 2
        if w.sum() <= 0:
            break
        step = umeyama(P[ok], Q, w + 1e-12, with_scale=True)
        M = step @ M
        new = float(np.sqrt(np.average(r ** 2, weights=w + 1e-12)))
        if abs(rmse - new) < 1e-6 * max(new, 1e-9):
            rmse = new
            break
        rmse = new
    return M, rmse
