"""Skin sliding along the surface, read from the texture: optical flow between the neutral
scan's texture carried by the registration and the capture scan's.

Geometry cannot see skin slide along itself (a lip drawn back over the teeth, a cheek
lifting up its own slope); the capture's texture can, wherever the skin has any (pores,
freckles, moles, the lip border, brows).  Each round:

1. the neutral scan's coloured points, attached to the fitted neutral (triangle and
   barycentric coordinates), are carried by the current registration: what the capture
   should look like if the registration were right;
2. that prediction and the capture scan are rendered as orthographic texture and depth
   images from a few views round the face (pixels as fine as the capture's point spacing);
3. OpenCV's DIS optical flow from prediction to capture, checked forward against backward,
   says where each visible vertex's skin really is; the capture's depth image lifts that
   pixel back to 3D;
4. the tangential part of those offsets, weighted by how much texture the vertex sees,
   becomes a smooth displacement field (membrane energy on the mesh, the still regions held);
   the caller's normal correction then puts the skin back onto the scan.

A round is kept only when it lowers the photometric mismatch between the two renders, so a
capture the registration already explains, or skin with no texture, is left as it was.
Given the registration's other candidate (the rest stage's, :mod:`adt_synthesis.capture_rest`),
both take a first round and the texture keeps the one whose skin then agrees with the
capture's (``choice_gain``): the scan's distance cannot tell two candidates that both lie on
it but put the skin in different places along it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import factorized
from fitting.scan.cleaning import median_spacing
from headmodel.geometry import mesh_edges, vertex_normals
from headmodel.surface_distance import SurfacePoints, attach_points
from adt_synthesis.texture_renders import (bilinear, framed_views, near_mask, render, texture_strength,
                                           to_uint8)

# the renders must differ by more than one 8-bit grey level where a round moves the skin:
# below that the capture's colour cannot say where the skin went (plain skin measured
# 0.0002-0.0007 there, freckled skin 0.0066-0.02; docs/capture_registration.md)
MIN_GREY_DIFFERENCE = 1.0 / 255.0

__all__ = ["TextureFlowOptions", "MIN_GREY_DIFFERENCE", "AttachedTexture", "attach_texture", "texture_slide",
           "capture_renders", "predicted_renders", "texture_targets", "smooth_field", "luminance"]


@dataclass(frozen=True)
class TextureFlowOptions:
    """Settings of the texture-flow step (defaults studied in docs/capture_registration.md,
    "Textured captures").

    views_deg      : yaws (degrees about the model's up axis) of the orthographic views
    pixel_spacings : the render's pixel in median nearest-neighbour spacings of the capture
                     (a random cloud's NN spacing is about half its points' mean spacing)
    max_side_px    : but no finer than the face's height or width over this many pixels
                     (a denser scan would only make the flow slower)
    max_pixel_mm   : a capture whose pixel would be coarser than this is too sparse to
                     resolve skin texture (the flow's 0.14 px noise is then as large as the
                     slides it should find) and skips the step: measured, a 0.72 mm pixel
                     (120k-200k-point scans) finds the slides, a 1.8-1.9 mm one (16k-point
                     captures) made most of its captures worse
    attach_mm      : neutral scan points further than this from the fitted neutral (hair,
                     neck below the cut) carry no texture
    depth_tol_mm   : a vertex is visible in a view when it lies this close to the view's
                     front surface
    min_facing     : cosine between a vertex normal and the view direction below which the
                     view's flow is not used (grazing skin is foreshortened)
    consistency_px : forward-backward flow disagreement that rejects a pixel
    patch_stride   : pixels between the DIS flow's patches at the finest scale
    texture_scale  : local contrast (grey levels 0-1 per pixel, the structure tensor's
                     smaller eigenvalue's square root) at which a vertex is half trusted
    smooth         : membrane weight of the displacement field (per edge, against vertex
                     weights of at most 1)
    max_offset_mm  : offsets longer than this are taken as mismatches
    shrink_px      : every slide of the smoothed field is shortened by this many pixels (the
                     flow's noise on still skin, two scans sampling one texture differently:
                     0.1 mm at the families' 0.72 mm pixel)
    rounds         : render-flow-correct rounds at most
    choice_gain    : relative drop of the mean grey difference round the face, after both
                     starts' first rounds, that makes :func:`texture_slide` go on from the
                     registration's other candidate instead (docs/capture_registration.md,
                     "Which candidate the texture keeps": a round's own bar, min_gain; over
                     seven families every switch from 2 % up helped, below it half hurt);
                     None: the other candidate is not judged
    min_gain       : relative drop of the photometric loss a round must bring to be kept
    """

    views_deg: tuple[float, ...] = (-45.0, 0.0, 45.0)
    pixel_spacings: float = 1.5
    max_side_px: int = 360
    max_pixel_mm: float = 1.2
    attach_mm: float = 1.5
    depth_tol_mm: float = 2.0
    min_facing: float = 0.5
    consistency_px: float = 0.75
    patch_stride: int = 4
    texture_scale: float = 0.005
    smooth: float = 1.0
    max_offset_mm: float = 10.0
    shrink_px: float = 0.14
    rounds: int = 5
    choice_gain: float | None = 0.02
    min_gain: float = 0.02


@dataclass(frozen=True)
class AttachedTexture(SurfacePoints):
    """Texture points fixed to a mesh (:class:`headmodel.surface_distance.SurfacePoints`),
    with grey level ``gray`` (S,) in [0, 1]."""

    gray: np.ndarray


def luminance(colors: np.ndarray) -> np.ndarray:
    """(S,) grey level of (S, 3) RGB colours in [0, 1] (Rec. 601 weights)."""
    return np.asarray(colors, np.float64) @ np.array([0.299, 0.587, 0.114])


def attach_texture(V0: np.ndarray, F: np.ndarray, points: np.ndarray, colors: np.ndarray, *,
                   max_mm: float = 1.5) -> AttachedTexture:
    """The neutral scan's coloured points (S, 3) mm, (S, 3) RGB in [0, 1], both in the
    model's frame, attached to the fitted neutral V0 (n, 3), F (m, 3): those within
    ``max_mm`` of it, at their closest points."""
    at, keep = attach_points(points, V0, F, max_mm)
    return AttachedTexture(at.tri, at.bary, luminance(colors)[keep])


def _flows(pred8: np.ndarray, capt8: np.ndarray, patch_stride: int):
    """(forward, backward) DIS flows (H, W, 2) in pixels, prediction -> capture and back."""
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    dis.setFinestScale(0)                       # sub-pixel offsets matter here, not speed
    dis.setPatchStride(patch_stride)
    return dis.calc(pred8, capt8, None), dis.calc(capt8, pred8, None)


def capture_renders(views, P: np.ndarray, gray_P: np.ndarray, options: TextureFlowOptions = TextureFlowOptions()):
    """Per view the capture's (grey, depth, valid) renders (:func:`render`) of P (S, 3) in
    the model's frame with grey levels gray_P (S,), and the grey render's texture strength:
    made once, every round compares with them."""
    out = []
    for view in views:
        g, z, valid = render(view, P, gray_P, options.depth_tol_mm)
        out.append((g, z, valid, texture_strength(g.astype(np.float32))))
    return out


def predicted_renders(Y: np.ndarray, F: np.ndarray, texture: AttachedTexture, captured, views,
                      options: TextureFlowOptions = TextureFlowOptions()):
    """(renders, diffs): per view the (grey, depth, valid) render of the neutral texture as
    the registration Y (n, 3), F (m, 3) carries it, and its absolute grey difference (H, W)
    from the capture's render (:func:`capture_renders`), NaN where either has no data.  What
    a round's gate compares; the flow (:func:`texture_targets`) is needed only after it."""
    X = texture.carried(Y, F)
    renders, diffs = [], []
    for view, (gc, _, vc, _) in zip(views, captured):
        gp, zp, vp = render(view, X, texture.gray, options.depth_tol_mm)
        renders.append((gp, zp, vp))
        diffs.append(np.where(vp & vc, np.abs(gp - gc), np.nan))
    return renders, diffs


def texture_targets(Y: np.ndarray, F: np.ndarray, texture: AttachedTexture, captured, region: np.ndarray, views,
                    options: TextureFlowOptions = TextureFlowOptions(), renders=None):
    """Where the texture says each vertex's skin is, from the flow between the carried
    neutral texture and the capture.

    Y (n, 3) the current registration; F (m, 3); texture: the neutral's, attached; captured:
    :func:`capture_renders` of the capture in ``views`` (the renders' framing, ``framed_views``,
    fixed over the rounds so their pixels compare); region (n,) bool the vertices to match;
    renders: :func:`predicted_renders` of Y when already made
    returns (offsets (n, 3) tangential mm, weights (n,) in [0, 1], per view the absolute grey
    difference of the two renders (H, W), NaN where either has no data)
    """
    o = options
    renders, diffs = predicted_renders(Y, F, texture, captured, views, o) if renders is None else renders
    Nv = vertex_normals(Y, F)
    best = np.zeros(len(Y))
    offsets = np.zeros_like(Y)
    for view, (gc, zc, vc, strength_c), (gp, zp, vp) in zip(views, captured, renders):
        both = vp & vc
        if both.sum() < 100:
            continue
        p8, c8 = to_uint8(np.where(vp, gp, np.median(gp[vp])), np.where(vc, gc, np.median(gp[vp])), both)
        fwd, bwd = _flows(p8, c8, o.patch_stride)
        cols, rows, z = view.project(Y)
        facing = Nv @ -view.d
        seen = region & (facing >= o.min_facing)
        H, W = view.shape
        seen &= (cols >= 1) & (cols < W - 2) & (rows >= 1) & (rows < H - 2)
        seen[seen] &= bilinear(vp.astype(np.float32), cols[seen], rows[seen]) > 0.99
        seen[seen] &= np.abs(bilinear(zp, cols[seen], rows[seen]) - z[seen]) < o.depth_tol_mm
        i = np.flatnonzero(seen)
        f = bilinear(fwd, cols[i], rows[i])
        tc, tr = cols[i] + f[:, 0], rows[i] + f[:, 1]
        back = bilinear(bwd, tc, tr)
        ok = (np.linalg.norm(f + back, axis=1) < o.consistency_px) & (tc >= 0) & (tc < W - 1) & (tr >= 0) & (tr < H - 1)
        ok[ok] &= bilinear(vc.astype(np.float32), tc[ok], tr[ok]) > 0.99
        i, tc, tr = i[ok], tc[ok], tr[ok]
        T = view.lift(tc, tr, bilinear(zc, tc, tr))
        D = T - Y[i]
        D -= np.sum(D * Nv[i], axis=1, keepdims=True) * Nv[i]         # along the surface only
        # texture both renders show: a capture too sparse or blurred to resolve the neutral's
        # texture cannot say where it went
        strength = np.minimum(bilinear(texture_strength(gp.astype(np.float32)), cols[i], rows[i]),
                              bilinear(strength_c, tc, tr))
        w = facing[i] * strength ** 2 / (strength ** 2 + o.texture_scale ** 2)
        w[np.linalg.norm(D, axis=1) > o.max_offset_mm] = 0.0
        better = w > best[i]
        best[i[better]] = w[better]
        offsets[i[better]] = D[better]
    return offsets, best, diffs


def smooth_field(F: np.ndarray, offsets: np.ndarray, weights: np.ndarray, still: np.ndarray, *,
                 smooth: float = 2.0, rounds: int = 2) -> np.ndarray:
    """(n, 3) displacements near ``offsets`` (n, 3) where ``weights`` (n,) trust them, smooth
    over the mesh's edges F (m, 3), zero on ``still`` (n,) bool: the minimiser of
    sum_i w_i |d_i - o_i|^2 + smooth sum_edges |d_i - d_j|^2, the still vertices pinned;
    then ``rounds`` - 1 reweightings that halve the trust of vertices the field
    disagrees with by over 1 mm (a flow mismatch)."""
    n = len(offsets)
    E = mesh_edges(F)
    A = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    A = A + A.T
    L = sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A
    w = np.asarray(weights, np.float64).copy()
    pin = np.where(still, 1e3, 0.0)
    d = np.zeros_like(offsets)
    for _ in range(max(rounds, 1)):
        solve = factorized(sp.csc_matrix(sp.diags(w + pin) + smooth * L + 1e-9 * sp.eye(n)))
        d = np.column_stack([solve(w * offsets[:, k]) for k in range(3)])
        off = np.linalg.norm(d - offsets, axis=1) > 1.0
        w = np.where(off, 0.5 * w, w)
    return d


def _loss(diffs, mask_views) -> tuple[float, float]:
    """(sum, pixels) of the grey differences (per view (H, W), NaN: no data) under the masks."""
    total, count = 0.0, 0
    for d, m in zip(diffs, mask_views):
        sel = (m > 0) & np.isfinite(d)
        total, count = total + float(d[sel].sum()), count + int(sel.sum())
    return total, count


def _compared(diffs_a, diffs_b, masks) -> tuple[float, float]:
    """Mean grey differences (a, b) over the pixels under ``masks`` where both have data."""
    both = [m * (np.isfinite(a) & np.isfinite(b)) for a, b, m in zip(diffs_a, diffs_b, masks)]
    sa, na = _loss(diffs_a, both)
    sb, nb = _loss(diffs_b, both)
    return sa / max(na, 1), sb / max(nb, 1)


def _round(Y, targets, ctx):
    """(proposal (n, 3), its renders, its grey differences, loss before, loss after) of one
    round from Y with its flow ``targets`` (offsets, weights, grey differences), or None when
    the round moves nothing or its gate refuses it (:func:`texture_slide`)."""
    F, texture, captured, region, views, still, onto_scan, o, shrink = ctx
    offsets, w, diffs = targets
    d = smooth_field(F, offsets, w, still, smooth=o.smooth)
    length = np.linalg.norm(d, axis=1, keepdims=True)
    d *= np.maximum(length - shrink, 0.0) / np.maximum(length, 1e-12)
    proposal = onto_scan(Y + d)
    moved = region & (np.linalg.norm(proposal - Y, axis=1) > shrink)
    if not moved.any():
        return None
    renders2, diffs2 = predicted_renders(proposal, F, texture, captured, views, o)
    masks = [np.maximum(near_mask(v, Y[moved]), near_mask(v, proposal[moved])) for v in views]
    a, b = _compared(diffs, diffs2, masks)
    if not (a > MIN_GREY_DIFFERENCE and b < a * (1.0 - o.min_gain)):
        return None
    return proposal, renders2, diffs2, a, b


def _first_round(Y, ctx) -> dict:
    """A start Y's state after its first round: start and points, rounds kept (0 or 1), the
    kept round's losses and renders (``next``, the next flow's start), the trusted share, and
    the mean grey difference round the region (what two starts are compared by)."""
    F, texture, captured, region, views, _, _, o, _ = ctx
    targets = texture_targets(Y, F, texture, captured, region, views, o)
    st = {"Y0": Y, "Y": Y, "kept": 0, "before": np.nan, "after": np.nan, "next": targets,
          "trusted": float((targets[1][region] > 0.5).mean())}
    r = _round(Y, targets, ctx)
    diffs = targets[2]
    if r is not None:
        st.update(Y=r[0], kept=1, before=r[3], after=r[4], next=(r[1], r[2]))
        diffs = r[2]
    total, count = _loss(diffs, [near_mask(v, st["Y"][region]) for v in views])
    st["grey"] = total / max(count, 1)
    return st


def texture_slide(Y: np.ndarray, F: np.ndarray, texture: AttachedTexture, P: np.ndarray, gray_P: np.ndarray,
                  region: np.ndarray, still: np.ndarray, onto_scan, options: TextureFlowOptions = TextureFlowOptions(),
                  other: np.ndarray | None = None):
    """(points (n, 3), info): Y (n, 3) moved along the surface where the capture's texture
    (P (S, 3) in the model's frame, grey gray_P (S,)) says the skin went, round by round;
    ``onto_scan(Y) -> (n, 3)`` puts a proposal back onto the scan (the registration's normal
    correction).  A round is kept when, over the pixels round the vertices it moves (by more
    than ``shrink_px`` pixels), it lowers the two renders' grey difference by ``min_gain``, from
    more than MIN_GREY_DIFFERENCE: judged where the change is, so a local slide is not lost
    in the whole face's sampling noise.

    other : (n, 3) a second start (the registration's other candidate), or None.  Both take
            their first round; the other goes on instead of Y when its mean grey difference
            round the region is then lower by ``choice_gain`` (``info["choice"]``)

    info: rounds kept (and ``skipped``: why, when the capture is too sparse, ``max_pixel_mm``),
    the grey difference before and after over the last round's pixels,
    the pixel (mm), the mean and largest slide (mm) over the region, the share of region
    vertices whose texture was trusted (weight over 0.5)
    """
    o = options
    extent = float(np.ptp(Y[region], axis=0)[:2].max())
    pixel = float(np.clip(max(o.pixel_spacings * median_spacing(P, sample=4000), extent / o.max_side_px), 0.3, 2.0))
    shrink = o.shrink_px * pixel
    if pixel > o.max_pixel_mm:
        return Y, {"rounds_kept": 0, "skipped": f"the capture is too sparse for its texture (pixel {pixel:.2f} mm, "
                   f"over {o.max_pixel_mm:g})", "loss_before": np.nan, "loss_after": np.nan, "pixel_mm": pixel,
                   "slide_mean_mm": 0.0, "slide_max_mm": 0.0, "trusted_share": 0.0}
    views = framed_views(Y, region, o.views_deg, pixel, vertex_normals(Y, F), o.min_facing)
    captured = capture_renders(views, P, gray_P, o)
    ctx = (F, texture, captured, region, views, still, onto_scan, o, shrink)
    st = _first_round(Y, ctx)
    choice = None
    if other is not None and o.choice_gain is not None:
        alt = _first_round(np.asarray(other, np.float64), ctx)
        switched = alt["grey"] < (1.0 - o.choice_gain) * st["grey"]
        choice = {"grey_first": st["grey"], "grey_other": alt["grey"], "switched": bool(switched)}
        st = alt if switched else st
    Y, kept, before, after = st["Y"], st["kept"], st["before"], st["after"]
    for k in range(kept, o.rounds if kept else 0):
        # after a kept round the next flow starts from that round's renders
        r = _round(Y, texture_targets(Y, F, texture, captured, region, views, o, renders=st["next"]), ctx)
        if r is None:
            break
        Y, kept, before, after = r[0], kept + 1, r[3], r[4]
        st["next"] = (r[1], r[2])
    slide = np.linalg.norm(Y - st["Y0"], axis=1)[region]
    info = {"rounds_kept": kept, "loss_before": before, "loss_after": after, "pixel_mm": pixel,
            "slide_mean_mm": float(slide.mean()), "slide_max_mm": float(slide.max()), "trusted_share": st["trusted"]}
    if choice is not None:
        info["choice"] = choice
    return Y, info
