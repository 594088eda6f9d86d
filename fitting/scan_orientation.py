"""Where the head is in a scan, which way it looks and how big it is, from no assumptions.

A scan arrives in its scanner's frame: y or z up, the face along +z, -z, +x, -y ..., in
metres, centimetres, millimetres or no unit at all, a head alone or a bust with shoulders,
a floor or a turntable beneath.  The profile stage (``fitting.profile``) wants it upright,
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

The winner gives the rotation, the head's scale (units: ``fitting.scan_units``) and a
similarity ``to_upright`` from the loaded scan to an upright, +z-facing frame in mm where the
generic head would sit scaled by the head's size; :func:`head_region` then cuts neck,
shoulders, floor and floaters away below the chin and around the head.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from headmodel.errors import InputError

__all__ = ["OrientOptions", "HeadTemplate", "Orientation", "head_template", "axis_frames",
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


@dataclass
class HeadTemplate:
    """The generic head as the search sees it: samples G (n, 3) mm with normals Gn (n, 3),
    face (n,) bool (the generic's face region), nose (3,), crown_y, neck_y (lowest skin y),
    chin_y; the generic's model frame: y up, face along +z."""

    G: np.ndarray
    Gn: np.ndarray
    face: np.ndarray
    nose: np.ndarray
    crown_y: float
    neck_y: float
    chin_y: float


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
    alternative: "Orientation | None" = None  # the best hypothesis far from this one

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


def head_template(V: np.ndarray, F: np.ndarray, face_mask: np.ndarray, nose: np.ndarray,
                  chin_y: float, *, n: int = 1200, seed: int = 0) -> HeadTemplate:
    """Template from the generic skin V (v, 3) mm, F (f, 3), its face region (v,) bool,
    nose tip (3,) and chin height: n area-uniform samples, face flags by nearest vertex."""
    from scipy.spatial import cKDTree

    from headmodel.geometry import face_normals, triangle_areas

    rng = np.random.default_rng(seed)
    area = triangle_areas(V, F)
    tri = rng.choice(len(F), n, p=area / area.sum())
    u, w = rng.random((2, n))
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    A, B, C = V[F[tri, 0]], V[F[tri, 1]], V[F[tri, 2]]
    G = A + u[:, None] * (B - A) + w[:, None] * (C - A)
    _, j = cKDTree(V).query(G)
    return HeadTemplate(G, face_normals(V, F)[tri], np.asarray(face_mask, bool)[j], np.asarray(nose, float),
                        float(V[:, 1].max()), float(V[:, 1].min()), float(chin_y))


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
    """About n points of P (N, 3) (voxel-thinned, then sampled) with their normals."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    cell = float(np.max(hi - lo)) / 70.0
    k = np.floor((P - lo) / max(cell, 1e-12)).astype(np.int64)
    _, first = np.unique(k, axis=0, return_index=True)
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


def _similarity(src, dst):
    """(s, R, t) least squares dst ~ s R src + t for paired (K, 3) arrays."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    X, Y = src - ms, dst - md
    U, S, Vt = np.linalg.svd(Y.T @ X)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / max((X ** 2).sum(), 1e-12))
    return s, R, md - s * R @ ms


class _Search:
    """One scan's search state: thinned points and normals, their tree, the template."""

    def __init__(self, P, N, tpl: HeadTemplate, opts: OrientOptions):
        from scipy.spatial import cKDTree

        self.P, self.N, self.tpl, self.opts = P, N, tpl, opts
        self.tree = cKDTree(P)
        rng = np.random.default_rng(1)
        # the screen's template: a third of the samples, half of them on the face
        face, rest = np.flatnonzero(tpl.face), np.flatnonzero(~tpl.face)
        m = opts.screen_template // 2
        self.screen_idx = np.r_[rng.choice(face, min(m, len(face)), replace=False),
                                rng.choice(rest, min(m, len(rest)), replace=False)]
        self.reverse_idx = rng.choice(len(P), min(len(P), 1500), replace=False)

    def fit(self, s, R, t, iterations, start_dist_mm=40.0, end_dist_mm=8.0, *, two_way=True):
        """Trimmed similarity ICP from (s, R, t) (generic mm -> scan units); the screen
        goes one way (generic -> scan) on a subset, the refinement both ways."""
        from scipy.spatial import cKDTree

        G, Gn = self.tpl.G, self.tpl.Gn
        if not two_way:
            G, Gn = G[self.screen_idx], Gn[self.screen_idx]
        for it in range(iterations):
            frac = it / max(iterations - 1, 1)
            dmax = s * (start_dist_mm * (end_dist_mm / start_dist_mm) ** frac)
            X, Xn = s * G @ R.T + t, Gn @ R.T
            d, j = self.tree.query(X, distance_upper_bound=dmax)
            ok = np.isfinite(d)
            ok[ok] &= np.einsum("ij,ij->i", Xn[ok], self.N[j[ok]]) > 0.3
            src, dst = G[ok], self.P[j[ok]]
            if two_way:  # scan -> generic, for the scan points inside the head's box
                Pr = self.P[self.reverse_idx]
                lo, hi = X.min(axis=0) - 10.0 * s, X.max(axis=0) + 10.0 * s
                inside = self.reverse_idx[np.all((Pr > lo) & (Pr < hi), axis=1)]
                d2, i2 = cKDTree(X).query(self.P[inside], distance_upper_bound=dmax)
                ok2 = np.isfinite(d2)
                ok2[ok2] &= np.einsum("ij,ij->i", Xn[i2[ok2]], self.N[inside[ok2]]) > 0.3
                src = np.vstack([src, G[i2[ok2]]])
                dst = np.vstack([dst, self.P[inside[ok2]]])
            if len(src) < 30:
                break
            s_new, R, t = _similarity(src, dst)
            s = float(np.clip(s_new, 0.6 * s, 1.6 * s))  # one step never runs off in size
        return s, R, t

    def score(self, s, R, t, *, screen: bool = False) -> float:
        """Share of the generic's face samples within face_hit_mm of the scan (normals
        agreeing, weighted down with distance), plus ``rest_weight`` times the same share
        of its other samples: a face matched to a crown leaves the rest of the head in air."""
        tpl, o = self.tpl, self.opts
        G, Gn, face = tpl.G, tpl.Gn, tpl.face
        if screen:
            G, Gn, face = G[self.screen_idx], Gn[self.screen_idx], face[self.screen_idx]
        X, Xn = s * G @ R.T + t, Gn @ R.T
        d, j = self.tree.query(X, distance_upper_bound=s * o.face_hit_mm)
        ok = np.isfinite(d)
        ok[ok] &= np.einsum("ij,ij->i", Xn[ok], self.N[j[ok]]) > 0.5
        w = np.zeros(len(X))
        w[ok] = 1.0 - (d[ok] / (s * o.face_hit_mm)) ** 2
        return float(w[face].mean() + o.rest_weight * w[~face].mean()) / (1.0 + o.rest_weight)

    def starts(self, R, s):
        """Two placements (t (3,)) of the generic at rotation R, scale s."""
        tpl, P = self.tpl, self.P
        u, f, l = R[:, 1], R[:, 2], R[:, 0]
        h = P @ u
        top = np.percentile(h, 99.5)
        slab = P[h > top - s * 250.0]
        if len(slab) < 20:
            return []
        fr = slab @ f
        nose = slab[fr >= np.percentile(fr, 99.0)].mean(axis=0)
        lat = np.median(slab @ l)
        front = np.percentile(fr, 99.5)
        a = nose - s * R @ tpl.nose
        b = (u * (top - s * tpl.crown_y) + f * (front - s * tpl.nose[2])
             + l * (lat - s * tpl.nose[0]))
        return [a, b]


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
    from fitting.scan_units import rough_unit_candidates

    P = np.asarray(points, np.float64)
    Ps, Ns = _thin(P, normals, options.n_scan)
    if Ns is None or len(Ns) != len(Ps) or not np.all(np.isfinite(Ns)):
        Ns = _normals(Ps)
    search = _Search(Ps, Ns, template, options)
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
    distinct = [h for h in refined[1:] + pitched if _angle_deg(R, h[2]) > options.distinct_deg]
    if distinct:
        sc2, s2, R2, t2 = max(distinct, key=lambda h: h[0])
        try:
            out.alternative = _make(s2, R2, t2, sc2, best, units, loaded_unit_mm, out.hypotheses)
        except InputError:
            out.alternative = None
    return out


def _make(s, R, t, score, runner, units, loaded_unit_mm, count) -> Orientation:
    """Orientation of the similarity (s, R, t) (generic mm -> loaded units)."""
    from fitting.scan_units import check_declared_unit, infer_unit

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
    from fitting.scan_units import check_declared_unit, infer_unit

    keys = [k for k in generic_pos if k in scan_pos]
    if len(keys) < 4:
        return None
    s, R, t = _similarity(np.array([generic_pos[k] for k in keys]), np.array([scan_pos[k] for k in keys]))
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
