"""fitting.rigid: Umeyama similarity from landmark pairs, robust ICP (rigid and with scale)."""

import numpy as np
from scipy.spatial.transform import Rotation

from fitting.rigid import (decompose_similarity, icp, invert, reflection_matrix, similarity_matrix,
                           transform_normals, transform_points, umeyama)


def _bumpy_cloud(n=6000, seed=0):
    """A closed, asymmetric bumpy blob (no rotational symmetry): points (n, 3), normals."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = 80 + 8 * np.sin(3 * d[:, 0]) * np.cos(2 * d[:, 1]) + 6 * d[:, 2] ** 3 + 5 * d[:, 0] * d[:, 1]
    P = d * r[:, None] * np.array([1.0, 1.3, 0.9])
    import open3d as o3d
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20))
    N = np.asarray(pc.normals)
    N[np.einsum("ij,ij->i", N, P) < 0] *= -1
    return P, N


def test_umeyama_recovers_a_known_similarity():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(12, 3)) * 50
    R = Rotation.from_rotvec([0.3, -0.5, 0.2]).as_matrix()
    M = similarity_matrix(1.37, R, [10.0, -4.0, 300.0])
    dst = transform_points(M, src)
    est = umeyama(src, dst)
    assert np.allclose(est, M, atol=1e-9)
    s, R2, t = decompose_similarity(est)
    assert abs(s - 1.37) < 1e-9 and np.allclose(R2, R, atol=1e-9)
    rigid = umeyama(src, transform_points(similarity_matrix(1.0, R, t), src), with_scale=False)
    assert np.allclose(rigid[:3, :3], R, atol=1e-9)


def test_umeyama_weights_ignore_a_bad_pair():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(8, 3)) * 40
    M = similarity_matrix(0.9, Rotation.from_rotvec([0, 0.4, 0]).as_matrix(), [1, 2, 3])
    dst = transform_points(M, src)
    dst[0] += 30.0
    w = np.ones(8)
    w[0] = 0.0
    assert np.allclose(umeyama(src, dst, w + 1e-15), M, atol=1e-6)
    assert not np.allclose(umeyama(src, dst), M, atol=1e-2)


def test_matrix_helpers_round_trip():
    R = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix()
    M = similarity_matrix(2.0, R, [5, 6, 7])
    assert np.allclose(invert(M) @ M, np.eye(4))
    Rf = reflection_matrix([1, 0, 0], [3, 0, 0])
    assert np.allclose(transform_points(Rf, [[5.0, 1, 2]]), [[1.0, 1, 2]])
    n = transform_normals(M, np.array([[0, 0, 1.0]]))
    assert np.isclose(np.linalg.norm(n), 1.0) and np.allclose(n[0], R @ [0, 0, 1])


def test_icp_recovers_a_15_degree_pose():
    P, N = _bumpy_cloud()
    R = Rotation.from_rotvec(np.radians(15) * np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])).as_matrix()
    M = similarity_matrix(1.0, R, [4.0, -3.0, 2.0])
    src = transform_points(invert(M), P[::2])
    est, rmse = icp(src, P, N, max_dist=30.0, iterations=60)
    est, rmse = icp(src, P, N, init=est, max_dist=5.0, iterations=60)
    err = np.linalg.norm(transform_points(est, src) - P[::2], axis=1)
    # exact correspondences: 3e-14-6e-14 mm over five clouds (docs/thresholds_fitting.md)
    assert err.max() < 0.05, err.max()


def test_icp_with_scale_recovers_a_similarity():
    P, N = _bumpy_cloud(seed=3)
    R = Rotation.from_rotvec([0.0, np.radians(8), 0.0]).as_matrix()
    M = similarity_matrix(1.06, R, [2.0, 1.0, -1.0])
    src = transform_points(invert(M), P[::3])
    est, _ = icp(src, P, N, max_dist=20.0, with_scale=True, iterations=300)
    s, _, _ = decompose_similarity(est)
    # five clouds: scale 1e-6-1e-5 off, median 0.11-0.19 mm (docs/thresholds_fitting.md)
    assert abs(s - 1.06) < 2e-3
    err = np.linalg.norm(transform_points(est, src) - P[::3], axis=1)
    assert np.median(err) < 0.3
