"""Small geometric kernels on plain arrays: rotations, normals, areas.

Everything here is vectorized; shapes are given in each docstring.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from headmodel._normals_kernel import normal_sums

__all__ = ["axis_angle_matrix", "matrix_axis_angle", "apply_matrix", "vertex_normals", "boundary_edges",
           "face_normals", "triangle_areas", "mesh_edges", "vertex_gradient"]


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about ``axis`` (3,), right-hand rule.

    A zero axis gives the identity (VRML readers see ``0 0 0 0`` in the wild).
    """
    axis = np.asarray(axis, dtype=np.float64)
    n = np.linalg.norm(axis)
    if n < 1e-15 or angle == 0.0:
        return np.eye(3)
    x, y, z = axis / n
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.array([
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ])


def matrix_axis_angle(R: np.ndarray) -> np.ndarray:
    """(4,) axis x y z + angle of a (3, 3) rotation; identity gives (0, 0, 1, 0)."""
    from scipy.spatial.transform import Rotation

    rv = Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_rotvec()
    angle = float(np.linalg.norm(rv))
    if angle < 1e-15:
        return np.array([0.0, 0.0, 1.0, 0.0])
    return np.concatenate([rv / angle, [angle]])


def apply_matrix(points: np.ndarray, M: np.ndarray) -> np.ndarray:
    """points (N, 3), M (4, 4) affine -> (N, 3)."""
    points = np.asarray(points, dtype=np.float64)
    return points @ M[:3, :3].T + M[:3, 3]


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """V (N, 3), F (T, 3) -> (T, 3) unit normals (zero for degenerate triangles)."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def mesh_edges(F: np.ndarray) -> np.ndarray:
    """F (T, 3) triangles -> (E, 2) int the unique edges, each as (low, high) vertex index,
    sorted.  The result is read-only: it is shared between calls on the same triangles."""
    F = np.ascontiguousarray(F)
    return _edges(F.dtype.str, F.shape, F.tobytes())


@lru_cache(maxsize=16)
def _edges(dtype: str, shape: tuple, data: bytes) -> np.ndarray:
    # one registration asks for the same Face's edges a dozen times (every normal
    # correction, colour pass and control graph); the sort is the expensive part
    F = np.frombuffer(data, dtype=dtype).reshape(shape)
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    E = np.unique(E, axis=0)
    E.setflags(write=False)
    return E


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """F (T, 3) triangles -> (B, 2) int64 the edges of one triangle only (a mesh's rim and hole
    borders), each as (low, high) vertex index, sorted."""
    F = np.asarray(F, dtype=np.int64)
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    u, c = np.unique(E, axis=0, return_counts=True)
    return u[c == 1]


def triangle_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """V (N, 3), F (T, 3) -> (T,) areas."""
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """V (N, 3), F (T, 3) -> (N, 3) area-weighted unit vertex normals."""
    V, F = np.asarray(V), np.asarray(F)
    if V.dtype == np.float64 and F.size and 0 <= F.min() and F.max() < len(V):
        out = normal_sums(V, F)             # compiled: the same bits, a tenth of the time
    else:                                   # other dtypes and numpy's index errors as they were
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        out = np.zeros_like(V, dtype=np.float64)
        for k in range(3):
            np.add.at(out, F[:, k], n)
    ln = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, ln, out=np.zeros_like(out), where=ln > 0)


def vertex_gradient(V: np.ndarray, F: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Gradient along the surface of a per-vertex field, linear over each triangle.

    V (N, 3), F (T, 3), C (N, K) the field (colour channels, say) -> (N, 3, K): at every
    vertex the area-weighted mean of its triangles' gradients (units of C per unit of V).
    Degenerate triangles count with zero weight.
    """
    C = np.asarray(C, dtype=np.float64).reshape(len(V), -1)
    e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
    # the gradient g of a linear field solves [e1; e2] g = [dC1; dC2] in the triangle's plane,
    # the minimum-norm solution of that 2 x 3 system
    G = np.linalg.pinv(np.stack([e1, e2], axis=1))                         # (T, 3, 2)
    dC = np.stack([C[F[:, 1]] - C[F[:, 0]], C[F[:, 2]] - C[F[:, 0]]], axis=1)  # (T, 2, K)
    w = triangle_areas(V, F)
    g = np.einsum("tij,tjk->tik", G, dC) * w[:, None, None]
    out = np.zeros((len(V), 3, C.shape[1]))
    total = np.zeros(len(V))
    for k in range(3):
        np.add.at(out, F[:, k], g)
        np.add.at(total, F[:, k], w)
    return out / np.maximum(total, 1e-300)[:, None, None]
