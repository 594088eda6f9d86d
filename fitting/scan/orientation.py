"""Where the head is in a scan, which way it looks and how big it is, from no assumptions.

A scan arrives in its scanner's frame: y or z up, the face along +z, -z, +x, -y ..., in
metres, centimetres, millimetres or no unit at all, a head alone or a bust with shoulders,
a floor or a turntable beneath.  The profile stage (``fitting.scan.profile``) wants it upright,
facing +z, in mm.  Here every hypothesis of frame and size is tried and scored by how well
the generic head fits it:

1. hypotheses: the 24 axis-aligned frames and the 24 frames of the scan's principal axes
   (a turned or bowed head is between axis frames), each at four sizes (the scan's extent
   read as a face, a head, a bust, a torso), each placed twice (the generic's nose on the
   most forward point of the top 250 mm along the frame's up, or its crown on the top);
2. a coarse similarity fit of the generic head per hypothesis: trimmed, normal-compatible
   ICP in both directions (generic -> scan so the head is found inside a bust, scan ->
   generic so it does not shrink into it), a few iterations for all, more for the best;
3. the score: how much of the generic's face region lands on the scan (within 6 mm, the
   normals agreeing), and, at half weight, how much of the rest of its head, in [0, 1]
   (a face matched onto a crown leaves the rest in the air); the best wins, and its margin over the best hypothesis
   more than 45 degrees away says how sure the choice is.

The winner gives the rotation, the head's scale (units: ``fitting.scan.units``) and a
similarity ``to_upright`` from the loaded scan to an upright, +z-facing frame in mm where the
generic head would sit scaled by the head's size; :func:`head_region` then cuts neck,
shoulders, floor and floaters away below the chin and around the head.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from fitting.scan.coarse_head_fit import CoarseHeadFit, HeadTemplate, similarity_from_pairs
from headmodel.errors import InputError
from fitting.scan.units import check_declared_unit, infer_unit, rough_unit_candidates

__all__ = ["OrientOptions", "Orientation", "axis_frames",
           "orient_scan", "orientation_from_landmarks", "head_region", "frame_label"]


@dataclass(frozen=True)
class OrientOptions:
    """Search settings (generic-head mm unless said)."""

    n_scan: int = 3000          # scan points the search works on (voxel-thinned)
    n_template: int = 1200      # generic samples
    screen_template: int = 300  # generic samples in the screen (half on the face)
    screen_iterations: int = 3  # coarse ICP iterations for every hypothesis
    refine_iterations: int = 12
    refine_count: int = 6       # hypotheses refined after the screen
    scale_steps: tuple = (0.8, 0.9, 1.1, 1.2)  # sizes tried about the winner
    pitch_starts_deg: tuple = (0.0, -25.0, 25.0)  # the best screened, bowed and raised
    face_hit_mm: float = 6.0    # a generic face sample counts as on the scan within this
    rest_weight: float = 0.5    # weight of the rest of the head in the score
    distinct_deg: float = 45.0  # the runner-up is the best hypothesis this far from the winner
    alternatives: int = 2       # distinct runner-up frames kept for the face-evidence check


@dataclass
class Orientation:
    """to_upright (4, 4): similarity taking the loaded scan's points to the upright frame
    (mm, y up, face along +z, the generic's frame scaled by the head); rotation (3, 3) the
    model -> scan rotation; head_scale: scan units per generic mm; unit, unit_mm: the unit
    found (or declared) and mm per loaded unit; score, runner_up in [0, 1] (face share on the
    scan); frame: 'up +y, face +z' in the scan's axes; hypotheses: how many were tried."""

    to_upright: np.ndarray
    rotation: np.ndarray
    head_scale: float
    unit: str
    unit_mm: float
    score: float
    runner_up: float
    frame: str
    source: str = "search"
    hypotheses: int = 0
    details: dict = field(default_factory=dict)
    alternatives: list = field(default_factory=list)  # the best frames far from this one and each other

    @property
    def margin(self) -> float:
        return float(self.score - self.runner_up)

    def report(self) -> dict:
        """JSON-ready summary for metrics.json and the report."""
        return {"frame": self.frame, "source": self.source, "unit": self.unit,
                "mm_per_unit": round(float(self.unit_mm), 6), "head_scale_to_generic":
                round(float(self.head_scale * self.unit_mm), 4), "score": round(self.score, 3),
                "runner_up_score": round(self.runner_up, 3), "margin": round(self.margin, 3),
                "hypotheses": self.hypotheses, **self.details}


def axis_frames() -> list[np.ndarray]:
    """The 24 proper rotations (3, 3) that map coordinate axes onto signed coordinate axes."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = np.zeros((3, 3))
            R[list(perm), [0, 1, 2]] = signs
            if np.linalg.det(R) > 0:
                out.append(R)
    return out


def frame_label(R: np.ndarray) -> str:
    """'up +y, face +z (8 deg off)': where the model's up (y) and facing (z) point in the scan."""
    names = ("x", "y", "z")

    def axis(v):
        i = int(np.argmax(np.abs(v)))
        return f"{'+' if v[i] > 0 else '-'}{names[i]}", np.degrees(np.arccos(min(1.0, abs(v[i]))))

    (up, a1), (face, a2) = axis(R[:, 1]), axis(R[:, 2])
    return f"up {up}, face {face} ({max(a1, a2):.0f} deg off)"


def _thin(P: np.ndarray, N: np.ndarray | None, n: int, seed: int = 0):
    """About n points of P (N, 3) (one per cell of a 70-cell grid over the extent, then
    sampled) with their normals."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    cell = max(float(np.max(hi - lo)) / 70.0, 1e-12)
    k = np.minimum(np.floor((P - lo) / cell).astype(np.int64), 70)
    _, first = np.unique((k[:, 0] * 71 + k[:, 1]) * 71 + k[:, 2], return_index=True)
    if len(first) > n:
        first = np.random.default_rng(seed).choice(first, n, replace=False)
    return P[first], None if N is None else N[first]


def _normals(P: np.ndarray) -> np.ndarray:
    """(N, 3) PCA normals of a thinned cloud, turned away from the centroid."""
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=16))
    N = np.asarray(pcd.normals).copy()
    N[np.einsum("ij,ij->i", N, P - P.mean(axis=0)) < 0] *= -1
    return N


def _rot_x(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _principal_frames(P: np.ndarray, skip_within_deg: float = 20.0) -> list[np.ndarray]:
    """The 24 frames of the principal axes of P (N, 3), less those within skip_within_deg of
    an axis frame (a scan whose axes are the scanner's adds nothing)."""
    _, vec = np.linalg.eigh(np.cov((P - P.mean(axis=0)).T))
    if np.linalg.det(vec) < 0:
        vec[:, 0] *= -1
    axes = axis_frames()
    out = [vec @ R for R in axes]
    return [R for R in out if min(_angle_deg(R, A) for A in axes) > skip_within_deg]


def _angle_deg(R1, R2) -> float:
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def orient_scan(points: np.ndarray, normals: np.ndarray | None, template: HeadTemplate, *,
                units: str = "auto", loaded_unit_mm: float = 1.0,
                options: OrientOptions = OrientOptions()) -> Orientation:
    """Find the head in a scan (points (N, 3) as loaded, normals (N, 3) or None).

    units : "auto" or the declared unit, whose factor ``loaded_unit_mm`` the loaded points
    already carry (then only the frame is searched and the unit is checked).
    """

    P = np.asarray(points, np.float64)
    Ps, Ns = _thin(P, normals, options.n_scan)
    if Ns is None or len(Ns) != len(Ps) or not np.all(np.isfinite(Ns)):
        Ns = _normals(Ps)
    search = CoarseHeadFit(Ps, Ns, template, options)
    # auto: the loaded points are file units and each factor a guess of mm per unit;
    # declared: they are mm already
    factors = rough_unit_candidates(P, "auto") if units == "auto" else [1.0]
    frames = axis_frames() + _principal_frames(Ps)
    screened = []
    for R in frames:
        for f in factors:
            s0 = 1.0 / f
            for t0 in search.starts(R, s0):
                s, Rf, t = search.fit(s0, R, t0, options.screen_iterations, two_way=False)
                screened.append((search.score(s, Rf, t, screen=True), s, Rf, t))
    if not screened:
        raise ValueError("no head-sized structure found in the scan")
    screened.sort(key=lambda x: -x[0])
    # bowed and raised heads: the best hypotheses again, pitched about the head's centre
    c0 = template.G.mean(axis=0)
    pitched = []
    for _, s, R, t in screened[:options.refine_count]:
        for deg in options.pitch_starts_deg:
            Rp = R @ _rot_x(deg)
            tp = s * R @ c0 + t - s * Rp @ c0
            s1, R1, t1 = search.fit(s, Rp, tp, options.screen_iterations * 2, start_dist_mm=25.0,
                                    end_dist_mm=8.0, two_way=False)
            pitched.append((search.score(s1, R1, t1), s1, R1, t1))
    pitched.sort(key=lambda x: -x[0])
    refined = []
    for _, s, R, t in pitched[:3]:
        s, R, t = search.fit(s, R, t, options.refine_iterations, start_dist_mm=15.0, end_dist_mm=5.0)
        refined.append((search.score(s, R, t), s, R, t))
    refined.sort(key=lambda x: -x[0])
    # ICP with missing data is loose in scale (a generic too big matches a bowed head's
    # face to its brow): the score decides among nearby sizes
    sc0, s0, R0, t0 = refined[0]
    for f in options.scale_steps:
        c = s0 * R0 @ c0 + t0  # rescale about the head's centre
        s1, R1, t1 = search.fit(s0 * f, R0, c - s0 * f * R0 @ c0, options.refine_iterations // 2,
                                start_dist_mm=10.0, end_dist_mm=5.0)
        refined.append((search.score(s1, R1, t1), s1, R1, t1))
    refined.sort(key=lambda x: -x[0])
    best, s, R, t = refined[0]
    others = [sc for sc, _, R2, _ in refined[1:] + pitched if _angle_deg(R, R2) > options.distinct_deg]
    runner = max(others) if others else 0.0
    out = _make(s, R, t, best, runner, units, loaded_unit_mm, len(screened) + len(pitched))
    kept = [R]
    for sc2, s2, R2, t2 in sorted(refined[1:] + pitched, key=lambda h: -h[0]):
        if len(out.alternatives) == options.alternatives:
            break
        if all(_angle_deg(K, R2) > options.distinct_deg for K in kept):
            kept.append(R2)
            try:
                out.alternatives.append(_make(s2, R2, t2, sc2, best, units, loaded_unit_mm, out.hypotheses))
            except InputError:  # a declared unit this frame's size contradicts: not a candidate
                pass
    return out


def _make(s, R, t, score, runner, units, loaded_unit_mm, count) -> Orientation:
    """Orientation of the similarity (s, R, t) (generic mm -> loaded units)."""

    # s: loaded units per generic mm, so a generic-sized head has 1 / s mm per loaded unit
    if units == "auto":
        unit, unit_mm = infer_unit(1.0 / s)
        k = unit_mm
    else:
        check_declared_unit(units, loaded_unit_mm / s)
        unit, unit_mm, k = units, loaded_unit_mm, 1.0
    return Orientation(_upright(R, t, k), R, s, unit, unit_mm, score, runner, frame_label(R), "search", count)


def _upright(R, t, k) -> np.ndarray:
    """(4, 4) loaded points -> upright mm: Q = k R^T (P - t)."""
    M = np.eye(4)
    M[:3, :3] = k * R.T
    M[:3, 3] = -k * R.T @ t
    return M


def orientation_from_landmarks(generic_pos: dict, scan_pos: dict, *, units: str = "auto",
                               loaded_unit_mm: float = 1.0) -> Orientation | None:
    """Orientation from >= 4 given landmarks (label -> (3,) generic mm / loaded scan units):
    their similarity fixes frame and size at once.  None with fewer than 4."""

    keys = [k for k in generic_pos if k in scan_pos]
    if len(keys) < 4:
        return None
    s, R, t = similarity_from_pairs(np.array([generic_pos[k] for k in keys]), np.array([scan_pos[k] for k in keys]))
    if units == "auto":
        unit, unit_mm = infer_unit(1.0 / (s * loaded_unit_mm))
        k = unit_mm / loaded_unit_mm
    else:
        check_declared_unit(units, loaded_unit_mm / s)
        unit, unit_mm, k = units, loaded_unit_mm, 1.0
    return Orientation(_upright(R, t, k), R, s, unit, unit_mm, 1.0, 0.0, frame_label(R), "landmarks", 1)


def head_region(Q: np.ndarray, template: HeadTemplate, head_size: float, *,
                below_neck_mm: float = 10.0, margin_mm: float = 60.0) -> np.ndarray:
    """(N,) bool: the upright scan's points Q (N, 3) mm that belong to the head: above the
    generic's neck cut (scaled by head_size, the head's size over the generic's) less
    ``below_neck_mm``, and within ``margin_mm`` of the generic's box elsewhere (hair, hats
    stay; shoulders, a floor, a turntable and far floaters go)."""
    G = template.G * head_size
    lo, hi = G.min(axis=0) - margin_mm, G.max(axis=0) + margin_mm
    lo[1] = template.neck_y * head_size - below_neck_mm
    return np.all((Q > lo) & (Q < hi), axis=1)
