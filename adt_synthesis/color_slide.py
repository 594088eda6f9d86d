"""A colour-matched correction after the prior: lets the skin slide along the surface.

The prior and the correction along the normals keep whatever tangential motion the generic
family gives; where the person's skin moves along the surface (a cheek lifting up its own
slope, the lips drawn back in joy) geometry cannot tell.  A coloured capture scan can, where
the skin's colour changes (lip borders, brows, lids, nostrils): the neutral's vertex colours
(sampled from the neutral scan) are matched to the capture scan's with a few soft non-rigid
ICP stages (fitting.nonrigid.nricp, closest points in [position, colour]) whose template is the
prior's result, so the stiffness holds that shape and only what the colour asks for moves.
The still regions are held where the rigid alignment put them.  Of the step only its
tangential part is kept, smoothed (trusted where the colour changes) and shrunk by the
slide a still face gets from it; the normal correction then puts the skin back onto the
scan.  The step is kept only when it lowers a scan-side loss (colour mismatch at the
vertices, geometry not worse), so a capture the prior already explains is left as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
from headmodel.options import with_changes
from fitting.nonrigid.nricp import normal_refine, nricp
from fitting.scan.fit_scan import COLOR_WEIGHT_MM
from headmodel.geometry import mesh_edges, vertex_normals

__all__ = ["ColorSlideOptions", "color_slide", "color_slides", "color_loss", "informative", "smooth_tangential", "COLOR_SCHEDULE"]

# (stiffness, correspondence distance mm, iterations): soft, short reach (the prior has put
# the skin within a few mm), all of them colour-matched.  Over five synthetic subjects
# (docs/tuning_constants_adt.md) twice as stiff was worse on 17 of 51 captures and better on
# 3 (joy 63 lost a pass, +0.37 mm); half as stiff was mixed (18 better, 11 worse, a lid's step
# let through).  On synth_0005 alone: two stages (2, 0.8) 0-0.04 mm worse, a coarser node
# graph (800 nodes) found too little on joy 63 and lift_r_cheek 150 (refused)
COLOR_SCHEDULE = ((3.0, 5.0, 3), (1.5, 4.0, 3), (0.8, 3.0, 2))
GRAD_MIN = 0.02               # colour change per mm (0-1 units) that makes a vertex's match trusted
# edge weight of the tangential smoothing.  Over five synthetic subjects (docs/tuning_constants_adt.md)
# 20 was worse on 18 of 51 captures; 5 better on 27 of 90 by up to 0.1 mm but let lids, a brow
# and an eyeball turn (its gain 2.7 -> 4.2 %) through MIN_GAIN, worse by up to 0.05 mm
SMOOTH = 10.0
# a still capture (an eyeball turn) gets a slide of ~0.1 mm from the step, the two scanners
# sampling the colour edges differently; shrinking every slide by this much takes it away
# (pitch_l_eyeball_30000 with the step forced: 0.128 mm mean error unshrunk, 0.070 at 0.15)
SHRINK_MM = 0.15
PIN_WEIGHT = 3.0              # NRICP landmark weight holding the still regions
# relative colour-loss drop a step (and each further pass) must bring.  Over five synthetic
# subjects (docs/tuning_constants_adt.md, color_slide MIN_GAIN) a step gaining under 2 % was
# worse kept on 25 of 30 captures (lids, brows, corner stretches), one gaining 3-5 % better on
# 11 of 17 and worse on 2 by <= 0.04 mm; 2-3 % is mixed, so the threshold is the top of that
# band, not a gap.  Still captures (eyeball turns, three subjects) gain 0.0-2.7 %: refused,
# 0.3 points under it
MIN_GAIN = 0.03
MAX_GEOMETRY_LOSS = 1.05      # the geometric loss may not rise more than this factor
PASSES = 3                    # steps from the last accepted one (joy 63: 2.32 / 2.14 / 2.05 mm after 1 / 2 / 3)


def _normalised(Cv: np.ndarray, Cs: np.ndarray, Y: np.ndarray, P: np.ndarray, region: np.ndarray):
    """Template (n, 3) and scan (S, 3) colours minus their medians over the same skin (the
    region's vertices and their closest scan points), so the two scanners' framing (a
    frontal capture, a whole-head neutral) does not shift one against the other."""
    from scipy.spatial import cKDTree

    _, j = cKDTree(P).query(Y[region])
    return Cv - np.median(Cv[region], axis=0), Cs - np.median(Cs[j], axis=0)


def informative(Y: np.ndarray, F: np.ndarray, C: np.ndarray, min_grad: float | None = None) -> np.ndarray:
    """(n,) bool: vertices of Y (n, 3), F (m, 3) where the colour C (n, 3) changes by at
    least ``min_grad`` per mm along some edge: there a colour match can say where the skin
    went along the surface; elsewhere (plain cheek) it only follows noise."""

    E = mesh_edges(F)
    g = np.linalg.norm(C[E[:, 0]] - C[E[:, 1]], axis=1) / np.maximum(np.linalg.norm(Y[E[:, 0]] - Y[E[:, 1]], axis=1), 1e-9)
    out = np.zeros(len(Y))
    np.maximum.at(out, E[:, 0], g)
    np.maximum.at(out, E[:, 1], g)
    return out >= (GRAD_MIN if min_grad is None else min_grad)


def smooth_tangential(Y: np.ndarray, F: np.ndarray, delta: np.ndarray, sure: np.ndarray,
                      smooth: float, still: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) the tangential part of a step delta (n, 3) at Y (n, 3), F (m, 3), smoothed:
    argmin_t sum_i w_i |t_i - delta_i|^2 + smooth sum_edges |t_a - t_b|^2, w 1 where the
    colour is informative (``sure`` (n,) bool), 0.05 elsewhere.  A colour match on plain
    skin is mostly noise of the point-to-point correspondences; what is coherent over
    several centimetres (a lift, a lip corner drawn up) survives the smoothing."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    Nv = vertex_normals(Y, F)
    t = delta - np.einsum("ij,ij->i", delta, Nv)[:, None] * Nv
    E = mesh_edges(F)
    n, ne = len(Y), len(E)
    M = sp.coo_matrix((np.r_[-np.ones(ne), np.ones(ne)], (np.r_[np.arange(ne), np.arange(ne)],
                       np.r_[E[:, 0], E[:, 1]])), shape=(ne, n)).tocsr()
    w = np.where(sure, 1.0, 0.05)
    if still is not None:           # held in place: a strong pull to no slide at all
        t = np.where(still[:, None], 0.0, t)
        w = np.where(still, 10.0, w)
    lu = splu((sp.diags(w) + smooth * (M.T @ M)).tocsc())
    out = lu.solve(w[:, None] * t)
    return out - np.einsum("ij,ij->i", out, Nv)[:, None] * Nv


def color_loss(Y: np.ndarray, P: np.ndarray, N: np.ndarray, Cv: np.ndarray,
               Cs: np.ndarray, region: np.ndarray, max_dist: float = 3.0, k: int = 6) -> tuple[float, float]:
    """(colour loss, geometric loss) of a fit Y (n, 3) against a scan P, N, Cs
    (S, 3); Cv (n, 3) the template colours, both normalised; region (n,) bool.

    Colour: mean |Cv - the scan's colour at the vertex|, each channel clipped to 0.1 (hair
    or a tooth beside the lip must not swamp it), over region vertices with a scan point
    within ``max_dist``.  The scan's colour there is interpolated from its ``k`` nearest
    points (inverse distance), not taken from the nearest one: a step that only snaps
    vertices onto scan points must not look like a better match.  Geometry: mean
    Cauchy-robust point-to-plane distance (scale 1 mm) to the nearest point, same vertices."""
    from scipy.spatial import cKDTree

    d, j = cKDTree(P).query(Y[region], k=k, distance_upper_bound=max_dist)
    ok = np.isfinite(d[:, 0])
    if ok.sum() < 10:
        return float("inf"), float("inf")
    d, j = d[ok], j[ok]
    w = np.where(np.isfinite(d), 1.0 / np.maximum(d, 0.05), 0.0)
    jj = np.minimum(j, len(P) - 1)
    Ci = np.einsum("mk,mkc->mc", w, Cs[jj]) / w.sum(axis=1, keepdims=True)
    dc = np.clip(np.abs(Cv[region][ok] - Ci), 0.0, 0.1).sum(axis=1)
    r = np.einsum("ij,ij->i", Y[region][ok] - P[jj[:, 0]], N[jj[:, 0]])
    return float(dc.mean()), float(np.mean(np.log1p(r * r)))


@dataclass(frozen=True)
class ColorSlideOptions:
    """Settings of :func:`color_slide` and :func:`color_slides` (meanings in their docstrings); passes is color_slides' alone."""

    still: np.ndarray | None = None
    refine_smooth: float = 12.0
    force: bool = False
    passes: int = PASSES


def color_slide(Y: np.ndarray, F: np.ndarray, P: np.ndarray, N: np.ndarray, border, Cv: np.ndarray,
                Cs: np.ndarray, region: np.ndarray, options: ColorSlideOptions | None = None,
                **changes) -> tuple[np.ndarray, dict]:
    """Colour-matched soft NRICP from Y (n, 3) mm (the prior's result) onto the scan P, N
    (S, 3), border (S,) bool or None, with colours Cv (n, 3) per vertex and Cs (S, 3) per
    scan point in [0, 1]; region (n,) bool: the vertices the loss is taken on (the face).

    Returns (points (n, 3), info).  The result is Y itself unless the step lowers the colour
    loss by MIN_GAIN (relative) with the geometric loss at most MAX_GEOMETRY_LOSS times
    what it was; ``force`` keeps the step regardless (to measure what it does where the rule
    would refuse it; the pipeline never forces it: the neutral scan's baseline goes
    through the same rule)."""
    o = with_changes(ColorSlideOptions, options, changes)
    still, refine_smooth, force = o.still, o.refine_smooth, o.force
    # the neutral fit's mm per colour unit in the correspondence search (40 or 160 here: within 0.03 mm)

    Cv_n, Cs_n = _normalised(np.asarray(Cv, float), np.asarray(Cs, float), Y, P, region)
    before = color_loss(Y, P, N, Cv_n, Cs_n, region)
    still = np.zeros(len(Y), bool) if still is None else np.asarray(still, bool)
    # the still regions are where the rigid alignment put them: held there
    pins = (np.flatnonzero(still), Y[still]) if still.any() else None
    res = nricp(Y, F, P, N, border, schedule=COLOR_SCHEDULE, colors=(Cv_n, Cs_n), landmarks=pins,
                landmark_weight=PIN_WEIGHT, color_weight=COLOR_WEIGHT_MM,
                color_stages=len(COLOR_SCHEDULE), refine_smooth=refine_smooth)
    t = smooth_tangential(Y, F, res.points - Y, informative(Y, F, Cv), SMOOTH, still)
    size = np.linalg.norm(t, axis=1, keepdims=True)
    Z = Y + t * np.clip(1.0 - SHRINK_MM / np.maximum(size, 1e-12), 0.0, None)
    res.points = normal_refine(Z, F, P, N, border, smooth=refine_smooth)
    after = color_loss(res.points, P, N, Cv_n, Cs_n, region)
    agree = res.info.get("color_agreement", 0.0)
    gain = 1.0 - after[0] / max(before[0], 1e-12)
    accepted = force or (agree >= 0.2 and gain >= MIN_GAIN and after[1] <= MAX_GEOMETRY_LOSS * before[1])
    info = {"color_loss": [before[0], after[0]], "geometry_loss": [before[1], after[1]],
            "color_agreement": agree, "accepted": bool(accepted)}
    return (res.points if accepted else Y), info


def color_slides(Y: np.ndarray, F: np.ndarray, P: np.ndarray, N: np.ndarray, border, Cv: np.ndarray,
                 Cs: np.ndarray, region: np.ndarray, options: ColorSlideOptions | None = None,
                 **changes) -> tuple[np.ndarray, dict]:
    """:func:`color_slide` repeated from its own result while it is accepted, at most
    ``passes`` times (each pass reaches a few mm: the soft stiffness and the shrink hold
    one pass short of a wide slide).  Same arguments and result; info of the first pass
    plus ``passes``, the number kept."""
    o = with_changes(ColorSlideOptions, options, changes)
    still, refine_smooth, force, passes = o.still, o.refine_smooth, o.force, o.passes
    Z, info = color_slide(Y, F, P, N, border, Cv, Cs, region, still=still,
                          refine_smooth=refine_smooth, force=force)
    info["passes"] = int(info["accepted"])
    while info["accepted"] and info["passes"] < passes:
        Z2, more = color_slide(Z, F, P, N, border, Cv, Cs, region, still=still,
                               refine_smooth=refine_smooth, force=force)
        if not more["accepted"]:
            break
        Z, info["passes"] = Z2, info["passes"] + 1
        info["color_loss"][1], info["geometry_loss"][1] = more["color_loss"][1], more["geometry_loss"][1]
    return Z, info
