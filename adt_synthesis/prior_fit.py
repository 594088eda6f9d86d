"""The generic motion as a prior for a scan capture, fitted to the scan before refining.

A capture scan shows the motion only along the surface normals: a jaw that also glides
forward, or a lip that rolls, slides along the surface where geometry cannot see it.  The
generic head's table of the captured parameter supplies that tangential part, but the
person's motion is not the generic one (a larger or smaller opening, a glide the generic
hinge lacks).  So the prior is a small family instead of one pose: the captured parameter's
generic table at a free amplitude plus the generic tables that move the same vertices
(thrust_jaw and shift_jaw with open_jaw, push_b_lip with raise_b_midlip), each at a free
amplitude, fitted to the scan by Gauss-Newton on point-to-plane distances.  A handful of
unknowns over hundreds of vertices whose normals point every way is well determined even
where each single vertex only sees its normal component.  An expression or viseme also gets
its low-level parts (:mod:`adt_synthesis.prior_components`), a lone one-way table a wider
copy of itself tried besides (:mod:`adt_synthesis.prior_widen`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adt_synthesis.intervals import evaluate_piecewise
from headmodel.options import with_changes
from headmodel.geometry import vertex_normals

__all__ = ["PriorFitOptions", "PosePriorOptions", "MotionPrior", "fit_prior", "fit_prior_pose", "OWN_RANGE", "RELATED_REACH", "MIN_GAIN", "COMPOSITE_MIN_GAIN"]

# the captured parameter's own amplitude may move within this fraction of the captured one
OWN_RANGE = (0.4, 1.25)
# related tables may reach this multiple of their table's borders
RELATED_REACH = 2.0
# a fitted family replaces the generic pose only when it lowers the robust scan loss by this
# fraction: fits gaining less follow geometry that differs for other reasons (teeth,
# eyeball, fit error): on synth_0005 those that hurt (an eyelid closing onto the eyeball,
# lower_t_midlip) gained 3-4 %; kept, the hinge family's flips under 5 % lose 0.27 mm (4 of
# 4) and the synthetic subjects' lips at 2-6 % lose up to 0.02 mm.  Between 5 and 10 % the
# gain does not say which, and on motion the project did not make it is mostly right: over
# the three ICT-FaceKit families (real people's motion) 12 captures gained that much and
# were refused at 10 %: kept, 8 of them are better, by 2.04 mm in all (the hinge's 4 there
# +0.06 mm; docs/tuning_constants_adt.md "MIN_GAIN on the capture families")
MIN_GAIN = 0.05
# ... but an expression or viseme fitted as its own mix of low-level parts
# (:mod:`adt_synthesis.prior_components`) whenever the mix lowers the loss at all: the
# parts move within none to twice their generic share, so the fit cannot wander onto teeth
# or eyeball, and most of what it changes (corners drawn back, cheeks up) is along the
# surface, where the loss sees little.  On synth_0005 the joy fits gained 0.2-3 % and,
# kept, took joy 21/42/63 from 0.64/1.31/2.04 to 0.56/0.97/1.43 mm
COMPOSITE_MIN_GAIN = 0.0


@dataclass
class MotionPrior:
    """A family of Face poses: points(x) = base + sum_k table_k(x_k).

    base   : (V, 3) local Face points of the neutral
    tables : per member (borders (B,), vertices (M,), displacements (M, B-1, 3), FAPU mm)
    x0     : (K,) starting amplitudes (FAP units): the captured one's, 0 for the others
    names  : (K,) FAP names, the captured parameter first
    own    : how many leading members are the captured parameter (its bands, see
             :func:`motion_prior`)
    parts  : (K,) amplitudes of a composite's low-level parts (:mod:`adt_synthesis.prior_components`)
             with the captured parameter's own at 0: a second starting point, or None
    limits : {member index: (lo, hi)} bounds of those parts (none to twice their share)
    wide   : the same family with a wider copy of the captured table
             (:mod:`adt_synthesis.prior_widen`), tried besides it, or None
    """

    base: np.ndarray
    tables: list
    x0: np.ndarray
    names: list
    own: int = 1
    parts: np.ndarray | None = None
    limits: dict = field(default_factory=dict)
    wide: "MotionPrior | None" = None

    def displacement(self, x) -> np.ndarray:
        """(V, 3) local motion at amplitudes x (K,)."""
        out = np.zeros_like(self.base)
        for (b, v, D, s), a in zip(self.tables, np.asarray(x, float)):
            if a != 0:
                out[v] += evaluate_piecewise([a], b, D, s)[0]
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(K,), (K,) amplitude limits of the fit: the captured parameter stays inside its
        table's borders (past them a curved generic table only extrapolates) and on
        its captured side within [OWN_RANGE] x its captured amplitude (a fit that wanders
        further is matching something else: teeth, the eyeball)."""
        # the related tables are (nearly) linear: twice their range is still their motion
        lo = np.array([RELATED_REACH * float(b[0]) for b, *_ in self.tables])
        hi = np.array([RELATED_REACH * float(b[-1]) for b, *_ in self.tables])
        k = self.own
        a = float(self.x0[0])
        own = sorted((OWN_RANGE[0] * a, OWN_RANGE[1] * a))
        lo[:k] = max(float(self.tables[0][0][0]), own[0])
        hi[:k] = min(float(self.tables[0][0][-1]), own[1])
        if lo[0] > hi[0]:                 # captured outside the generic table's range
            lo[:k] = hi[:k] = a
        elif self.parts is not None:      # a composite may be all parts and none of itself
            lo[:k] = min(lo[0], 0.0)
        for i, (a_lo, a_hi) in self.limits.items():
            lo[i], hi[i] = a_lo, a_hi
        return lo, hi

    def points(self, x=None) -> np.ndarray:
        return self.base + self.displacement(self.x0 if x is None else x)

    def slopes(self, x) -> np.ndarray:
        """(K, V, 3) d points / d x_k (mm per FAP unit), central differences (the tables
        are piecewise linear, so this is the slope of the interval x_k lies in)."""
        J = np.zeros((len(self.tables),) + self.base.shape)
        for k, ((b, v, D, s), a) in enumerate(zip(self.tables, np.asarray(x, float))):
            h = 0.5
            J[k, v] = (evaluate_piecewise([a + h], b, D, s)[0] - evaluate_piecewise([a - h], b, D, s)[0]) / (2 * h)
        return J


@dataclass(frozen=True)
class PriorFitOptions:
    """Settings of :func:`fit_prior` (meanings in its docstring)."""

    starts: object = (1.0, 0.75, 0.5)
    schedule: object = (12.0, 8.0, 6.0, 4.0, 3.0, 3.0, 2.0, 2.0, 2.0)
    min_cos: float = 0.5
    robust_mm: float = 1.0
    damping: float = 1e-3
    min_gain: float | None = None


def fit_prior(prior: MotionPrior, to_world: np.ndarray, F: np.ndarray, P: np.ndarray, N: np.ndarray,
              border: np.ndarray | None = None, options: PriorFitOptions | None = None,
              **changes) -> tuple[np.ndarray, dict]:
    """Amplitudes (K,) of the family that bring the Face closest to the scan.

    to_world : (4, 4) Face local -> the frame of P; F (m, 3) Face triangles
    P, N     : (S, 3) scan points and unit normals in that frame (already rigidly aligned)
    border   : (S,) bool scan border points (no pull toward hole rims) or None
    starts   : the captured parameter's starting amplitudes, as fractions of the captured
               one (a generic hinge that opens too far lands the chin where no scan point
               is near: several starts, the best :func:`_score` wins)
    schedule : correspondence distance (mm) per Gauss-Newton step
    Each start minimises sum_i w_i (n_i . (p_i - y_i(x)))^2 with Cauchy weights w_i of
    scale ``robust_mm`` (a lip vertex matched to a tooth must not drag the jaw), Levenberg
    damping relative to the normal matrix's diagonal, inside :meth:`MotionPrior.bounds`.
    min_gain : the loss drop the fit must bring to replace the generic pose (None: MIN_GAIN,
               COMPOSITE_MIN_GAIN for an expression's parts).
    Returns (x, info: family names, start and fitted amplitudes, score before and after).
    """
    o = with_changes(PriorFitOptions, options, changes)
    starts, schedule, min_cos, robust_mm, damping = o.starts, o.schedule, o.min_cos, o.robust_mm, o.damping
    min_gain = o.min_gain
    from scipy.spatial import cKDTree

    R, t = to_world[:3, :3], to_world[:3, 3]
    tree = cKDTree(P)
    moving = np.abs(prior.slopes(prior.x0)).sum(axis=(0, 2)) > 0
    lo, hi = prior.bounds()
    target = (tree, P, N, border, R, t, F, moving, min_cos, robust_mm)
    best = None
    firsts = []
    for f in starts:
        x = prior.x0.astype(float).copy()
        x[:prior.own] *= f
        firsts.append(x)
    if prior.parts is not None:       # a composite also from its low-level decomposition
        firsts.append(np.asarray(prior.parts, float))
    for x in firsts:
        x = np.clip(x, lo, hi)
        for md in schedule:
            Y = prior.points(x) @ R.T + t
            ok, j, n = _matches(Y, F, tree, N, border, moving, md, min_cos)
            if ok.sum() < 3 * len(x):
                break
            r = np.einsum("ij,ij->i", P[j] - Y, n)[ok]
            A = np.einsum("kij,ij->ik", prior.slopes(x)[:, ok] @ R.T, n[ok])    # (n_ok, K)
            w = 1.0 / (1.0 + (r / robust_mm) ** 2)
            H = A.T @ (w[:, None] * A)
            H += damping * np.diag(np.diag(H) + 1e-12)
            x = np.clip(x + np.linalg.solve(H, A.T @ (w * r)), lo, hi)
        score = _score(prior.points(x) @ R.T + t, target)
        if best is None or score < best[0]:
            best = (score, x)
    start = _score(prior.points() @ R.T + t, target)
    if min_gain is None:
        min_gain = MIN_GAIN if prior.parts is None else COMPOSITE_MIN_GAIN
    accepted = best[0] <= (1.0 - min_gain) * start
    x = best[1] if accepted else prior.x0.astype(float)
    info = {"names": list(prior.names), "x0": prior.x0.tolist(), "x_fitted": best[1].tolist(),
            "x": x.tolist(), "score_start": start, "score": best[0], "accepted": bool(accepted)}
    return x, info


def _score(Y, target) -> float:
    """Mean robust point-to-plane loss over the family's moving vertices; a vertex with no
    scan point within 3 mm counts as 3 mm off (so a fit cannot win by leaving the scan)."""

    tree, P, N, border, _, _, F, moving, min_cos, robust_mm = target
    d, j = tree.query(Y[moving], distance_upper_bound=3.0)
    ok = np.isfinite(d)
    j = np.where(ok, j, 0)
    ok &= np.einsum("ij,ij->i", vertex_normals(Y, F)[moving], N[j]) > min_cos
    if border is not None:
        ok &= ~border[j]
    r = np.where(ok, np.einsum("ij,ij->i", P[j] - Y[moving], N[j]), 3.0)
    return float(np.mean(np.log1p((r / robust_mm) ** 2)))


# the pose refinement of :func:`fit_prior_pose` may move the rigid alignment at most this far
# (mm at the face's centroid, degrees): the still-region ICP is rarely off by more, and a
# larger step is the family trading pose for motion it cannot otherwise explain
POSE_MAX_MM = 5.0
POSE_MAX_DEG = 3.0
# ... and is kept when it lowers the robust loss over the face by this fraction: any drop.
# Over five synthetic subjects (docs/tuning_constants_adt.md, POSE_MIN_GAIN) the gains run
# continuously from -2.3 % to 13.6 %, with no gap for a threshold to sit in; the poses a 1 %
# threshold refused, kept instead, got better on 38 captures, stayed within 0.005 mm on 11 and
# got worse on 7 (worst: the wide jaw of one subject, +0.096 mm), and refusing the kept ones
# made 9 of 13 worse
POSE_MIN_GAIN = 0.0
# Cauchy scale of the pose fit: at 1 mm (fit_prior's) the skin the family leaves unexplained
# still pulled the pose (lift_r_cheek 150 1.12 -> 1.24 mm, open_jaw 1080 1.56 -> 1.60); at
# 0.3 mm, a few times the scanner's noise, it counts as outlier (1.10, 1.61 and refused)
POSE_ROBUST_MM = 0.3


@dataclass(frozen=True)
class PosePriorOptions:
    """Settings of :func:`fit_prior_pose` (meanings in its docstring)."""

    amplitudes: bool = True
    schedule: object = (6.0, 4.0, 3.0, 3.0, 2.0, 2.0, 2.0)
    min_cos: float = 0.5
    robust_mm: float = POSE_ROBUST_MM
    damping: float = 1e-3


def fit_prior_pose(prior: MotionPrior, to_world: np.ndarray, F: np.ndarray, P: np.ndarray, N: np.ndarray,
                   border: np.ndarray | None, x: np.ndarray, region: np.ndarray,
                   options: PosePriorOptions | None = None, **changes) -> tuple[np.ndarray, np.ndarray, dict]:
    """The rigid pose refined jointly with the family's amplitudes, over the whole face.

    The still-region ICP takes for rigid whatever moves the forehead, nose bridge or ears
    (a cheek lift drags the nose bridge); with the family's motion in the model the same
    robust point-to-plane loss, over the face and not only the still regions, tells the
    pose from the motion.  The pose is a small rigid motion T of the model's points (about
    their centroid), linearised around the current one at every Gauss-Newton step.

    x      : (K,) amplitudes to start from (:func:`fit_prior`'s)
    region : (V,) bool vertices the loss covers (with the family's moving ones)
    amplitudes : fit the amplitudes too (False: only the pose; for a family fit that
               :func:`fit_prior` refused, whose generic pose must stay as it is)
    Returns (x (K,), T (4, 4) model-side rigid motion in the frame of P, info); T is the
    identity and x unchanged unless the joint fit lowers the loss (:func:`_score` over the
    region) by POSE_MIN_GAIN and stays within POSE_MAX_MM / POSE_MAX_DEG.  Moving the model
    by T is moving the scan by T^-1: the caller does the latter and keeps the model's frame.
    """
    o = with_changes(PosePriorOptions, options, changes)
    amplitudes, schedule, min_cos, robust_mm = o.amplitudes, o.schedule, o.min_cos, o.robust_mm
    damping = o.damping
    from scipy.spatial import cKDTree
    from scipy.spatial.transform import Rotation

    R, t = to_world[:3, :3], to_world[:3, 3]
    tree = cKDTree(P)
    K = len(x) if amplitudes else 0
    lo, hi = prior.bounds()
    use = np.asarray(region, bool) | (np.abs(prior.slopes(prior.x0)).sum(axis=(0, 2)) > 0)
    target = (tree, P, N, border, R, t, F, use, min_cos, robust_mm)
    x0 = np.asarray(x, float).copy()
    c = (prior.points(x0) @ R.T + t)[use].mean(axis=0)
    Rd, td, xj = np.eye(3), np.zeros(3), x0.copy()

    def posed(x, Rd, td):
        return (prior.points(x) @ R.T + t - c) @ Rd.T + c + td

    for md in schedule:
        Y = posed(xj, Rd, td)
        ok, j, n = _matches(Y, F, tree, N, border, use, md, min_cos)
        if ok.sum() < 3 * (K + 6):
            break
        r = np.einsum("ij,ij->i", P[j] - Y, n)[ok]
        n_ok = n[ok]
        # d/d omega of n . (omega x q) is q x n; the amplitudes' slopes turn with the pose
        A = np.empty((len(r), 6 + K))
        A[:, :3] = np.cross(Y[ok] - c, n_ok)
        A[:, 3:6] = n_ok
        if K:
            A[:, 6:] = np.einsum("kij,ij->ik", prior.slopes(xj)[:, ok] @ (Rd @ R).T, n_ok)
        w = 1.0 / (1.0 + (r / robust_mm) ** 2)
        H = A.T @ (w[:, None] * A)
        H += damping * np.diag(np.diag(H) + 1e-12)
        step = np.linalg.solve(H, A.T @ (w * r))
        dR = Rotation.from_rotvec(step[:3]).as_matrix()
        Rd, td = dR @ Rd, dR @ td + step[3:6]
        if K:
            xj = np.clip(xj + step[6:], lo, hi)
    start = _score(posed(x0, np.eye(3), np.zeros(3)), target)
    score = _score(posed(xj, Rd, td), target)
    deg = float(np.degrees(Rotation.from_matrix(Rd).magnitude()))
    mm = float(np.linalg.norm(td))
    accepted = score <= (1.0 - POSE_MIN_GAIN) * start and mm <= POSE_MAX_MM and deg <= POSE_MAX_DEG
    T = np.eye(4)
    if accepted:
        T[:3, :3], T[:3, 3] = Rd, c + td - Rd @ c
    info = {"score_start": start, "score": score, "shift_mm": mm, "turn_deg": deg,
            "x_fitted": xj.tolist(), "accepted": bool(accepted)}
    return (xj if accepted else x0), T, info


def _matches(Y, F, tree, N, border, mask, max_mm, min_cos):
    """Closest scan points of the posed vertices Y (V, 3): (ok (V,) bool, index (V,), scan
    normal (V, 3)); ok needs a point within max_mm, compatible normals, not on the scan's
    border, and ``mask``."""

    d, j = tree.query(Y, distance_upper_bound=max_mm)
    ok = np.isfinite(d)
    j = np.where(ok, j, 0)
    n = N[j]
    ok &= (np.einsum("ij,ij->i", vertex_normals(Y, F), n) > min_cos) & mask
    if border is not None:
        ok &= ~border[j]
    return ok, j, n
