"""The registration resting on the capture where the generic family put a part elsewhere.

The generic motion family the registration starts from (:mod:`adt_synthesis.prior_fit`)
cannot say how a person's jaw turns: a hinge about another pivot comes out as the family's
nearest pose, the jaw turned the wrong way by 20-30 mm on the hinge family of
docs/capture_registration.md, and neither the normal correction nor closest points reach
that far.  But a jaw is a bone: the part the family moves furthest, taken as one rigid body
in its neutral shape and put on the capture scan by robust ICP from several fractions of
the family's own motion, lands within a few millimetres of the truth.  The rest of the face
follows it with a harmonic weight (1 on the part, 0 where the family barely moves, smooth
in between); the registration's normal correction then takes it onto the scan.

    rigid_part_on_scan(V0, Y, P, N)   ->  (ids, positions, rmse, M) or None
    blended_part(V0, F, Y, part)      ->  (V, 3) the start that follows the part

An as-rigid-as-possible refinement (ARAP against the neutral, point-to-plane data) was
measured after the blend and made it worse (docs/capture_registration.md): with data that
constrain only the normal direction, ARAP slides stretched skin back towards the neutral.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from headmodel.errors import InputError

__all__ = ["rigid_part_on_scan", "blended_part"]


def rigid_part_on_scan(V0: np.ndarray, Y: np.ndarray, P: np.ndarray, N: np.ndarray, *,
                       core_share: float = 0.5, fractions=(0.25, 0.5, 0.75, 1.0), min_motion_mm: float = 2.0):
    """(ids (h,), positions (h, 3), inlier RMSE mm, M (4, 4)) or None: the part Y (V, 3) moves furthest
    from V0 (V, 3) (over ``core_share`` of its 99th-percentile motion) put on the scan P, N
    (S, 3) as one rigid body: robust ICP from the rigid motion nearest to Y's and from
    ``fractions`` of it (a family that turns the jaw the wrong way puts it 20-30 mm off, out
    of one ICP's reach), the lowest RMSE kept.  A jaw is a bone: however the person's hinge
    differs from the family's, the part's neutral shape on the scan says where it went."""
    from scipy.spatial.transform import Rotation

    from adt_synthesis.rigid_parts import kabsch
    from fitting.rigid import icp, transform_points

    V0, Y, P, N = (np.asarray(a, dtype=np.float64) for a in (V0, Y, P, N))
    if V0.ndim != 2 or V0.shape[1] != 3 or Y.shape != V0.shape:
        raise InputError(f"rigid_part_on_scan: neutral {V0.shape} and registration {Y.shape} do not agree")
    if P.ndim != 2 or P.shape[1] != 3 or N.shape != P.shape:
        raise InputError(f"rigid_part_on_scan: scan points {P.shape} and normals {N.shape} do not agree")
    m = np.linalg.norm(Y - V0, axis=1)
    if m.max() < min_motion_mm:
        return None
    ids = np.flatnonzero(m > core_share * np.percentile(m, 99))
    if len(ids) < 30:
        return None
    R, t = kabsch(V0[ids], Y[ids])
    c = V0[ids].mean(axis=0)
    rv = Rotation.from_matrix(R).as_rotvec()
    best = None
    for f in fractions:
        Rf = Rotation.from_rotvec(rv * f).as_matrix()
        init = np.eye(4)
        init[:3, :3], init[:3, 3] = Rf, f * (R @ c + t) + (1.0 - f) * c - Rf @ c
        M, _ = icp(V0[ids], P, N, init=init, max_dist=8.0)
        M, rmse = icp(V0[ids], P, N, init=M, max_dist=3.0)
        if rmse <= 0.0:             # open3d's answer when no point matched: no pose
            continue
        if best is None or rmse < best[2]:
            best = (ids, transform_points(M, V0[ids]), float(rmse), M)
    return best


def blended_part(V0: np.ndarray, F: np.ndarray, Y: np.ndarray, part, *, quiet_share: float = 0.05) -> np.ndarray:
    """(V, 3): the registration Y (V, 3) drawn towards the neutral V0 (V, 3) moved by the rigid
    part's motion (:func:`rigid_part_on_scan`) with a harmonic weight over the mesh F (m, 3):
    1 on the part, 0 where Y barely moves (under ``quiet_share`` of its 99th-percentile
    motion: the still face and what the family leaves alone, the upper lip beside a jaw),
    smooth in between, so what the family does away from the part is kept."""
    from fitting.rigid import transform_points
    from headmodel.geometry import mesh_edges

    V0, Y = np.asarray(V0, dtype=np.float64), np.asarray(Y, dtype=np.float64)
    m = np.linalg.norm(Y - V0, axis=1)
    fixed = np.zeros(len(V0), bool)
    fixed[part[0]] = True
    quiet = m < quiet_share * np.percentile(m, 99)
    fixed |= quiet
    w = np.zeros(len(V0))
    w[part[0]] = 1.0
    D = _incidence(np.asarray(mesh_edges(F), dtype=np.int64), len(V0))
    L = (D.T @ D).tocsr()
    free = np.flatnonzero(~fixed)
    if len(free):
        from scipy.sparse.linalg import spsolve

        A = L[free][:, free] + 1e-9 * sp.identity(len(free))
        w[free] = np.clip(spsolve(A.tocsc(), -(L[free][:, np.flatnonzero(fixed)] @ w[fixed])), 0.0, 1.0)
    return Y + w[:, None] * (transform_points(part[3], V0) - Y)


def _incidence(E, n):
    """(E, n) csr: +1 at each edge's first vertex, -1 at its second."""
    ne = len(E)
    rows = np.r_[np.arange(ne), np.arange(ne)]
    return sp.coo_matrix((np.r_[np.ones(ne), -np.ones(ne)], (rows, np.r_[E[:, 0], E[:, 1]])),
                         shape=(ne, n)).tocsr()
