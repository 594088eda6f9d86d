"""Recognising rigid motion in captures: eyeballs, the jaw, the whole head.

A part that moves rigidly is better written as a Transform table (one rotation or
translation) than as thousands of vertex displacements: players apply it in hardware and
it stays exact at every amplitude.  These helpers take a node's points over several
captures and say whether the motion is one rotation about a fixed centre, or one
translation, linear in the amplitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["kabsch", "RigidFit", "fit_rigid_motion", "rotation_about_center"]


def kabsch(P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best rotation R (3, 3) and translation t (3,) with R @ P_i + t ≈ Q_i.

    P, Q : (N, 3) corresponding points (N >= 3, not collinear)
    """
    P = np.asarray(P, dtype=np.float64)
    Q = np.asarray(Q, dtype=np.float64)
    cp, cq = P.mean(axis=0), Q.mean(axis=0)
    H = (P - cp).T @ (Q - cq)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, cq - R @ cp


def rotation_about_center(R: np.ndarray, t: np.ndarray, center) -> float:
    """How far (model units) ``center`` (3,) moves under x -> R x + t: 0 if it is the pivot."""
    c = np.asarray(center, dtype=np.float64)
    return float(np.linalg.norm(R @ c + t - c))


@dataclass(frozen=True)
class RigidFit:
    """A rigid motion linear in the amplitude.

    kind      : 'rotation' or 'translation'
    axis      : (3,) unit rotation axis (rotation) or unit direction (translation)
    rate      : radians (rotation) or model units (translation) per FAP unit of amplitude
    residual  : worst RMS distance (model units) between the captures and the rigid model
    """

    kind: str
    axis: np.ndarray
    rate: float
    residual: float


def fit_rigid_motion(points: np.ndarray, captures: np.ndarray, amplitudes, *, center=None,
                     tol: float = 0.02) -> RigidFit | None:
    """Fit one rigid motion, linear in amplitude, to a part's captures.

    points     : (N, 3) neutral points of the part
    captures   : (n, N, 3) the part in each capture
    amplitudes : (n,) FAP amplitudes of the captures (non-zero)
    center     : (3,) pivot a rotation must keep fixed (the Transform's centre), or None
    tol        : largest RMS misfit (model units) still called rigid
    returns    : RigidFit, or None if the motion is not rigid and linear within ``tol``
    """
    P = np.asarray(points, dtype=np.float64)
    C = np.asarray(captures, dtype=np.float64)
    A = np.asarray(amplitudes, dtype=np.float64).reshape(-1)
    rotvecs, trans = [], []
    for Q in C:
        R, t = kabsch(P, Q)
        if np.sqrt(np.mean(np.sum((P @ R.T + t - Q) ** 2, axis=1))) > tol:
            return None
        from scipy.spatial.transform import Rotation

        rotvecs.append(Rotation.from_matrix(R).as_rotvec())
        trans.append(t)
    rotvecs, trans = np.array(rotvecs), np.array(trans)
    angles = np.linalg.norm(rotvecs, axis=1)
    if angles.max() < 1e-6:
        # pure translation: direction * rate * amplitude
        rate_vec = np.linalg.lstsq(A[:, None], trans, rcond=None)[0][0]
        rate = float(np.linalg.norm(rate_vec))
        if rate == 0.0:
            return None
        model = A[:, None, None] * rate_vec + P[None]
        res = float(np.sqrt(np.mean(np.sum((model - C) ** 2, axis=2), axis=1)).max())
        return RigidFit("translation", rate_vec / rate, rate, res) if res <= tol else None
    # rotation: a rotation vector proportional to the amplitude, about the given centre
    rate_vec = np.linalg.lstsq(A[:, None], rotvecs, rcond=None)[0][0]
    rate = float(np.linalg.norm(rate_vec))
    axis = rate_vec / rate
    from scipy.spatial.transform import Rotation

    c = P.mean(axis=0) if center is None else np.asarray(center, dtype=np.float64)
    res = 0.0
    for a, Q in zip(A, C):
        R = Rotation.from_rotvec(axis * rate * a).as_matrix()
        model = (P - c) @ R.T + c
        res = max(res, float(np.sqrt(np.mean(np.sum((model - Q) ** 2, axis=1)))))
    return RigidFit("rotation", axis, rate, res) if res <= tol else None
