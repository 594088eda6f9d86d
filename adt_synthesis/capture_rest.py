"""The registration resting on the capture where the generic family put a part elsewhere.

The generic motion family the registration starts from (:mod:`adt_synthesis.prior_fit`)
cannot say how a person's jaw turns: a hinge about another pivot comes out as the family's
nearest pose, the jaw turned the wrong way by 20-30 mm on the hinge family of
docs/capture_registration.md, and neither the normal correction nor closest points reach
that far.  But a jaw is a bone: the part the family moves furthest, taken as one rigid body
in its neutral shape and put on the capture scan by robust ICP from several fractions of
the family's own motion, lands within a few millimetres of the truth.  The rest of the face
follows it by a fraction of its screw motion per vertex, fitted to the scan from a harmonic
weight (1 on the part, 0 where the family barely moves, smooth in between;
:mod:`adt_synthesis._blend_weights`); the registration's normal correction then takes it
onto the scan.

    rigid_part_on_scan(V0, Y, P, N)          ->  (ids, positions, rmse, M) or None
    blended_part(V0, F, Y, part)             ->  (V, 3) the harmonic blend (the weight fit's start)
    fitted_blend(V0, F, Y, part, P, N)       ->  ((V, 3), info) the blend fitted to the scan

An as-rigid-as-possible refinement (ARAP against the neutral, point-to-plane data) was
measured after the blend and made it worse (docs/capture_registration.md): with data that
constrain only the normal direction, ARAP slides stretched skin back towards the neutral.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from adt_synthesis._blend_weights import WeightFit, fitted_weights, incidence, screw_fraction
from fitting.rigid import transform_points
from headmodel.errors import InputError
from headmodel.geometry import mesh_edges
from adt_synthesis.rigid_parts import kabsch
from fitting.rigid import icp

__all__ = ["rigid_part_on_scan", "blended_part", "fitted_blend", "WeightFit"]


def rigid_part_on_scan(V0: np.ndarray, Y: np.ndarray, P: np.ndarray, N: np.ndarray, *,
                       core_share: float = 0.5, fractions=(0.25, 0.5, 0.75, 1.0), min_motion_mm: float = 2.0):
    """(ids (h,), positions (h, 3), inlier RMSE mm, M (4, 4)) or None: the part Y (V, 3) moves furthest
    from V0 (V, 3) (over ``core_share`` of its 99th-percentile motion) put on the scan P, N
    (S, 3) as one rigid body: robust ICP from the rigid motion nearest to Y's and from
    ``fractions`` of it (a family that turns the jaw the wrong way puts it 20-30 mm off, out
    of one ICP's reach), the lowest RMSE kept.  A jaw is a bone: however the person's hinge
    differs from the family's, the part's neutral shape on the scan says where it went."""
    from scipy.spatial.transform import Rotation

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


def _harmonic(L, fixed: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(V,) or (V, k): ``values`` kept where ``fixed`` (V,) bool, harmonic over the graph
    Laplacian L (V, V) elsewhere (the smoothest field with those borders)."""
    out = np.array(values, dtype=np.float64)
    free, fx = np.flatnonzero(~fixed), np.flatnonzero(fixed)
    if len(free):
        A = (L[free][:, free] + 1e-9 * sp.identity(len(free))).tocsc()
        out[free] = spsolve(A, -(L[free][:, fx] @ out[fx])).reshape(out[free].shape)
    return out


def _part_and_quiet(V0, F, Y, part, quiet_share):
    """(L (V, V) graph Laplacian of F, on_part (V,) bool, quiet (V,) bool): where Y (V, 3)
    barely moves from V0 (V, 3): under ``quiet_share`` of its 99th-percentile motion."""
    m = np.linalg.norm(Y - V0, axis=1)
    on_part = np.zeros(len(V0), bool)
    on_part[part[0]] = True
    D = incidence(np.asarray(mesh_edges(F), dtype=np.int64), len(V0))
    return (D.T @ D).tocsr(), on_part, (m < quiet_share * np.percentile(m, 99)) & ~on_part


def blended_part(V0: np.ndarray, F: np.ndarray, Y: np.ndarray, part, *, quiet_share: float = 0.05) -> np.ndarray:
    """(V, 3): the registration Y (V, 3) drawn towards the neutral V0 (V, 3) moved by the rigid
    part's motion (:func:`rigid_part_on_scan`) with a harmonic weight over the mesh F (m, 3):
    1 on the part, 0 where Y barely moves (under ``quiet_share`` of its 99th-percentile
    motion: the still face and what the family leaves alone, the upper lip beside a jaw),
    smooth in between, so what the family does away from the part is kept.  The start of
    :func:`fitted_blend`, which rests the weight on the scan."""
    V0, Y = np.asarray(V0, dtype=np.float64), np.asarray(Y, dtype=np.float64)
    L, on_part, quiet = _part_and_quiet(V0, F, Y, part, quiet_share)
    w = np.clip(_harmonic(L, on_part | quiet, on_part.astype(np.float64)), 0.0, 1.0)
    return Y + w[:, None] * (transform_points(part[3], V0) - Y)


def fitted_blend(V0: np.ndarray, F: np.ndarray, Y: np.ndarray, part, P: np.ndarray, N: np.ndarray, *,
                 border=None, quiet_share: float = 0.05, fit: WeightFit = WeightFit()):
    """((V, 3), info): the face following the rigid part (:func:`rigid_part_on_scan`) by a
    weight fitted to the scan P, N (S, 3) (``border`` (S,) bool its edge points, or None):
    each vertex of V0 (V, 3) (mesh F (m, 3)) turned by w_i of the part's screw motion
    (:func:`adt_synthesis._blend_weights.fitted_weights`, from the harmonic weight of
    :func:`blended_part`), fitted wherever Y (V, 3) moves (over ``quiet_share`` of its
    99th-percentile motion) -- the part itself included, whose border may be skin the bone
    only pulls along.  Where Y barely moves it is kept; what it moves there is carried
    harmonically into the fitted zone (0 on the part), so the result has no seam.  The
    family's own motion inside the zone is not used: where it put the jaw elsewhere it is
    wrong there too (seed 0 at 1080 of docs/capture_registration.md: 0.66 -> 0.69 mm with
    it blended in, 0.33 without).  When the scan sees under ``fit.min_seen`` of the zone the
    harmonic blend is returned instead.  info: the fit's seen share, rms_mm, iterations,
    blend ("fitted" or "harmonic")."""
    V0, Y = np.asarray(V0, dtype=np.float64), np.asarray(Y, dtype=np.float64)
    L, on_part, quiet = _part_and_quiet(V0, F, Y, part, quiet_share)
    w0 = np.clip(_harmonic(L, on_part | quiet, on_part.astype(np.float64)), 0.0, 1.0)
    offset = _harmonic(L, on_part | quiet, np.where(quiet[:, None], Y - V0, 0.0))
    w, info = fitted_weights(V0, F, part[3], w0, ~quiet, P, N, fit, offset=offset, border=border)
    info["blend"] = "fitted" if info["seen"] >= fit.min_seen else "harmonic"
    if info["blend"] == "harmonic":
        # the scan shows too little of the zone for the fit to rest on it: the smooth guess
        return Y + w0[:, None] * (transform_points(part[3], V0) - Y), info
    out = screw_fraction(part[3], V0, w) + offset
    out[quiet] = Y[quiet]
    return out, info
