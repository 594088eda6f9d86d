"""The painted grid in a photo: paint mask -> skeleton -> junctions (sub-pixel) -> graph.

1. :func:`paint_mask`: the paint is a saturated dark blue on skin that is red-dominant, so a
   pixel is paint when its blueness (b - max(r, g)) stands out from the local skin's and its
   blue share of r + g + b is high; both are relative, so shading and blur matter little.
   Those are the lines' cores; :mod:`fitting.photo.paint_model` then learns this photo's
   paint against its skin from them and takes the whole lines (JPEG's half-resolution
   colour breaks thin lines into cores a fixed test cannot join).
2. :func:`skeleton`: ``cv2.ximgproc.thinning`` (Guo-Hall) to one-pixel centre lines.
3. :func:`junctions`: skeleton pixels with >= 3 branches (crossing number), merged within a
   couple of pixels (thinning splits an X into two T's); each is then placed at the least-
   squares intersection of straight lines fitted to its branches a few pixels away, where
   thinning no longer bends them (sub-pixel, independent of the skeleton's quantisation).
4. :func:`junction_graph`: two junctions are linked when a skeleton branch joins them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from fitting.photo.checks import MIN_LABELLED
from fitting.photo.paint_colour import direction_cores, find_paint_direction
from fitting.photo.paint_model import PaintModelOptions, learned_paint_mask, thinned

__all__ = ["SPUR_WIDTHS", "GridDetection", "paint_mask", "skeleton", "spurless", "pruned", "junctions", "junction_graph",
           "detect_grid", "junctions_outside"]

_NB = np.array([(-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1)])  # ring order


@dataclass
class GridDetection:
    """A photo's grid: points (J, 2) float64 sub-pixel junctions (x, y) px; edges (E, 2)
    int64 junction pairs linked by a painted line; edge_px (E,) float64 line length;
    mask (H, W) bool paint; skel (H, W) bool centre lines; refined (J,) bool junctions
    placed by their branch lines (see :func:`junctions`); paint_direction (3,) float64 unit
    RGB direction of a paint found by its colour (:func:`detect_grid`), None for the default
    dark blue; along_line (J,) bool junctions that are a spur's branch point on one line
    (SPUR_WIDTHS; None: not looked for)."""

    points: np.ndarray
    edges: np.ndarray
    edge_px: np.ndarray
    mask: np.ndarray
    skel: np.ndarray
    refined: np.ndarray | None = None
    paint_direction: np.ndarray | None = None
    along_line: np.ndarray | None = None


def junctions_outside(det: GridDetection, area: np.ndarray) -> GridDetection:
    """det without the junctions (and their lines' links) that fall in area (H, W) bool: the
    board, whose markers' edges cross like painted lines, or where no line shows
    (fitting.photo.outline.lined_area)."""
    H, W = area.shape
    xy = np.clip(np.round(det.points).astype(np.int64).reshape(-1, 2), 0, [W - 1, H - 1])
    keep = ~area[xy[:, 1], xy[:, 0]]
    if keep.all():
        return det
    both = keep[det.edges].all(axis=1)
    return replace(det, points=det.points[keep], edges=(np.cumsum(keep) - 1)[det.edges[both]],
                   edge_px=det.edge_px[both], refined=None if det.refined is None else det.refined[keep],
                   along_line=None if det.along_line is None else det.along_line[keep])


def paint_mask(image: np.ndarray, contrast: float = 20.0, rel_contrast: float = 0.2, floor: float = -25.0,
               share: float = 0.345, window: int = 31, region: np.ndarray | None = None) -> np.ndarray:
    """(H, W) bool paint pixels of ``image`` (H, W, 3) uint8 RGB.

    The blueness D = b - max(r, g) must exceed its local mean over ``window`` px (mostly
    skin, strongly negative) by ``contrast`` levels and by ``rel_contrast`` of the local
    brightness, so thin or blurred lines that only tint the skin still count while the shade
    does not; D must stay above ``floor`` and the blue share b / (r + g + b) above ``share``,
    which keeps grey wall and the whites of the eyes out, and blue above a quarter of the
    local brightness (paint is dark, but not black: board squares and noise are).
    region : optional (H, W) bool where paint may be (e.g. not the board)"""
    import cv2

    im = np.asarray(image, dtype=np.float32)
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    D = b - np.maximum(r, g)
    bg = cv2.blur(D, (window, window))
    total = r + g + b
    light = cv2.blur(total / 3.0, (window, window))
    m = ((D - bg > np.maximum(contrast, rel_contrast * light)) & (D > floor) & (b > share * (total + 1.0))
         & (b > 0.25 * light))
    return m & region if region is not None else m


SPUR_WIDTHS = 1.0
"""A skeleton branch that leaves a junction and ends free within this many line widths is a
spur of the thinning (a bump of a wobbly or blotchy line), not a painted line: its branch
point is a junction along one line (GridDetection.along_line), which the labelling's cover
does not count (fitting.photo.starts.covered).  docs/photo_study.md "Spurs" measures it."""


def skeleton(mask: np.ndarray, min_area: int = 30) -> np.ndarray:
    """(H, W) bool one-pixel centre lines of ``mask`` (H, W) bool, specks below min_area px dropped."""
    import cv2

    m = mask.astype(np.uint8) * 255
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    keep = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] >= min_area)
    keep = keep[keep > 0]
    return thinned(np.isin(lab, keep))


def spurless(skel: np.ndarray, mask: np.ndarray, spur_widths: float | None = None) -> np.ndarray:
    """(H, W) bool the skeleton skel (H, W) bool of mask (H, W) bool with its spurs no longer
    than spur_widths (None: SPUR_WIDTHS, looked up at the call) times the lines' mean width
    (the mask's area over its centre lines' length) cut off (:func:`pruned`).  A junction it
    takes away is along a line (GridDetection.along_line); the junctions and the photo's
    centre lines stay those of the whole skeleton."""
    w = SPUR_WIDTHS if spur_widths is None else spur_widths
    if w <= 0 or not skel.any():
        return skel
    return pruned(skel, w * mask.sum() / skel.sum())


def pruned(skel: np.ndarray, max_px: float) -> np.ndarray:
    """(H, W) bool the skeleton skel (H, W) bool without its spurs: its free ends are eaten
    back max_px pixels (what is shorter from a junction or on its own goes), then the ends
    left grow back the same length along the eaten pixels (a line that ends free keeps its
    length; a spur has no end left to grow from)."""
    import cv2

    n = int(round(max_px))
    kept = skel.copy()
    for _ in range(n):
        end = kept & _free_end(kept)
        if not end.any():
            break
        kept &= ~end
    # grown through the eaten pixels only: through the kept ones it would reach a spur's root
    eaten, grown = skel & ~kept, kept & _free_end(kept)
    for _ in range(n):
        grown |= (cv2.dilate(grown.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0) & eaten
    return kept | grown


def _free_end(skel: np.ndarray) -> np.ndarray:
    """(H, W) bool pixels whose skeleton neighbours (at most 3) form one run round them: the
    end of a line, or a spur's root beside the line it leaves; taking one away keeps the rest
    connected."""
    ring = _ring(skel).astype(np.int8)
    runs = ((ring == 0) & (np.roll(ring, -1, axis=0) == 1)).sum(axis=0)
    count = ring.sum(axis=0)
    return skel & (runs == 1) & (count <= 3)


def _ring(skel: np.ndarray) -> np.ndarray:
    """(8, H, W) bool the 8 neighbours of every pixel, in ring order."""
    p = np.pad(skel, 1)
    H, W = skel.shape
    return np.stack([p[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] for dy, dx in _NB])


def _branch_count(skel: np.ndarray) -> np.ndarray:
    """(H, W) int crossing number: 0 -> 1 transitions around each skeleton pixel."""
    ring = _ring(skel).astype(np.int8)
    trans = ((ring == 0) & (np.roll(ring, -1, axis=0) == 1)).sum(axis=0)
    # a neighbour pair (edge + corner) touching each other counts once; crossing number
    # alone undercounts dense 4-connected clusters, so also take the plain count
    count = ring.sum(axis=0)
    return np.where(skel, np.maximum(trans, np.where(count >= 4, 3, 0)), 0)


_MERGE_PX, _FIT_PX = 2.5, (3.0, 8.0)     # detect_grid's, split between _zones and _placed


def junctions(skel: np.ndarray, strength: np.ndarray, merge_px: float = _MERGE_PX,
              fit_px: tuple[float, float] = _FIT_PX):
    """Junctions of a skeleton.

    skel : (H, W) bool; strength : (H, W) float paint strength (0 off the paint); merge_px : junction pixels closer than this are one junction;
    fit_px : (inner, outer) radius of the branch pixels used for the line fits
    returns points (J, 2) float64 sub-pixel (x, y), label image (H, W) int32 of the junction
    zones (0 none, k+1 junction k), the skeleton branches without the zones (H, W) int32, and
    refined (J,) bool: two or more straight branches placed the junction (else it is a blob
    or a tight bend, kept for the graph but not trusted as a position)
    """
    pts, zl, branches = _zones(skel, merge_px)
    return _placed(pts, zl, branches, strength, fit_px)


def _zones(skel: np.ndarray, merge_px: float):
    """Junction zones of :func:`junctions` before their placement: centroids (J, 2), zone
    labels and branch labels; J alone is what :func:`detect_grid` compares two paints by."""
    import cv2

    jp = _branch_count(skel) >= 3
    k = int(np.ceil(merge_px))
    zone = cv2.dilate(jp.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)))
    zone &= skel.astype(np.uint8)
    n, zl = cv2.connectedComponents(zone, connectivity=8)
    # a zone with few junction pixels stays; centroids as the starting point
    ys, xs = np.nonzero(zl)
    lab = zl[ys, xs] - 1
    cnt = np.bincount(lab, minlength=n - 1).astype(np.float64)
    cx = np.bincount(lab, xs, minlength=n - 1) / np.maximum(cnt, 1)
    cy = np.bincount(lab, ys, minlength=n - 1) / np.maximum(cnt, 1)
    rest = skel & (zl == 0)
    _, branches = cv2.connectedComponents(rest.astype(np.uint8), connectivity=8)
    return np.stack([cx, cy], axis=1), zl, branches


def _placed(pts, zl, branches, strength, fit_px):
    for _ in range(2):          # re-centre the annulus on the estimate
        pts, ok = _refine(pts, strength, branches, fit_px)
    return pts, zl.astype(np.int32), branches.astype(np.int32), ok


def _refine(p0: np.ndarray, strength: np.ndarray, branches: np.ndarray, fit_px) -> np.ndarray:
    """(J, 2) least-squares intersection of the branch lines around each start point (J, 2).

    The lines are fitted to the paint itself (pixels weighted by ``strength`` (H, W), in an
    annulus fit_px around the start), not to the skeleton, whose thinning shifts even-width
    lines by half a pixel; each paint pixel belongs to the nearest skeleton branch
    (``branches`` (H, W) int32 labels), so arms that touch near the crossing stay apart."""
    from scipy.spatial import cKDTree

    r0, r1 = fit_px
    R = int(np.ceil(r1)) + 1
    yy, xx = np.mgrid[-R:R + 1, -R:R + 1]
    out = p0.copy()
    ok = np.zeros(len(p0), bool)
    H, W = strength.shape
    for j, (x, y) in enumerate(p0):
        ix, iy = int(round(x)), int(round(y))
        if ix - R < 0 or iy - R < 0 or ix + R >= W or iy + R >= H:
            continue
        win = (slice(iy - R, iy + R + 1), slice(ix - R, ix + R + 1))
        w, bl = strength[win], branches[win]
        gx, gy = xx + ix, yy + iy
        d = np.hypot(gx - x, gy - y)
        ring = (w > 0) & (d >= r0) & (d <= r1)
        sk = (bl > 0) & (d >= r0 - 1) & (d <= r1 + 1)
        if ring.sum() < 8 or sk.sum() < 4:
            continue
        sp = np.stack([gx[sk], gy[sk]], axis=1).astype(np.float64)
        q = np.stack([gx[ring], gy[ring]], axis=1).astype(np.float64)
        dd, nn = cKDTree(sp).query(q)
        lab = np.where(dd <= 3.0, bl[sk][nn], 0)
        wq = w[ring]
        A = np.zeros((2, 2))
        b = np.zeros(2)
        used = 0
        for k in np.unique(lab[lab > 0]):
            sel = lab == k
            if sel.sum() < 4:
                continue
            qk, wk = q[sel], wq[sel]
            c = (qk * wk[:, None]).sum(axis=0) / wk.sum()
            C = ((qk - c) * wk[:, None]).T @ (qk - c) / wk.sum()
            ev, evec = np.linalg.eigh(C)
            if ev[1] < 4.0 * ev[0]:          # not a line piece (a blob, a tight bend)
                continue
            nrm = evec[:, 0]
            A += np.outer(nrm, nrm)
            b += nrm * (nrm @ c)
            used += 1
        if used >= 2 and np.linalg.cond(A + 1e-3 * np.eye(2)) < 1e3:
            lam = 0.05
            xr = np.linalg.solve(A + lam * np.eye(2), b + lam * p0[j])
            if np.linalg.norm(xr - p0[j]) < r0 + 1.5:
                out[j] = xr
                ok[j] = True
    return out, ok


def junction_graph(zones: np.ndarray, branches: np.ndarray, n: int):
    """Junction pairs joined by a skeleton branch: edges (E, 2) int64 (i < j), length (E,) px.

    zones (H, W) int32 junction zone labels (k+1), branches (H, W) int32 branch labels"""
    import cv2

    # which zones each branch touches: look at branch pixels next to zone pixels
    zd = cv2.dilate(zones.astype(np.float32), np.ones((3, 3), np.uint8)).astype(np.int64)
    # dilate by max label is biased when two zones touch one branch end; take both labels
    ze = -cv2.dilate(-zones.astype(np.float32) - (zones == 0) * 1e9, np.ones((3, 3), np.uint8)).astype(np.int64)
    bl = branches.astype(np.int64)
    m = bl > 0
    pairs = np.concatenate([np.stack([bl[m], zd[m]], 1), np.stack([bl[m], ze[m]], 1)])
    pairs = pairs[(pairs[:, 1] > 0) & (pairs[:, 1] <= n)]
    pairs = np.unique(pairs, axis=0)
    length = np.bincount(bl[m], minlength=int(bl.max()) + 1).astype(np.float64)
    order = np.argsort(pairs[:, 0], kind="stable")
    pairs = pairs[order]
    starts = np.flatnonzero(np.r_[True, pairs[1:, 0] != pairs[:-1, 0]])
    counts = np.diff(np.r_[starts, len(pairs)])
    two = starts[counts == 2]
    e = np.stack([pairs[two, 1], pairs[two + 1, 1]], axis=1) - 1
    L = length[pairs[two, 0]]
    e = np.sort(e, axis=1)
    keep = e[:, 0] != e[:, 1]
    e, L = e[keep], L[keep]
    e, idx = np.unique(e, axis=0, return_index=True)
    return e.astype(np.int64), L[idx]


SWITCH_RATIO = 1.5
"""The colour found replaces the default dark blue when its grid has this many times the
junctions: white paint on dark skin leaves dark skin between its lines that the blue test
takes for lines (issue 18's second renderer: 109 such junctions against 300-odd along the
white), while on blue paint the colour found is the blue, within a few junctions of it."""


def detect_grid(image: np.ndarray, region: np.ndarray | None = None, *, learn: bool = True,
                paint_region: np.ndarray | None = None, **mask_options) -> GridDetection:
    """The grid of a photo (H, W, 3) uint8 RGB: junctions, graph, mask and skeleton.

    region : optional (H, W) bool where paint may be; mask_options go to :func:`paint_mask`
    learn  : grow the strict mask by the paint's colour learned from this photo
             (:mod:`fitting.photo.paint_model`), and weigh the line fits by its ridge
    paint_region : optional (H, W) bool the head (no board): the paint's colour is also
             looked for there (:mod:`fitting.photo.paint_colour`), and the grid taken along
             it when the default dark-blue paint gives fewer junctions than a fit needs, or
             SWITCH_RATIO times fewer than the colour found"""
    det = _lines(image, paint_mask(image, region=region, **mask_options), region, learn)
    if paint_region is not None:
        found = find_paint_direction(image, paint_region)
        other = _lines(image, direction_cores(image, found.u, paint_region), region, learn)
        # the two are compared by their junction count; only the paint taken has its
        # junctions placed, the line fits being the slowest step left
        if len(other.start) > len(det.start) and (len(det.start) < MIN_LABELLED
                                                   or len(other.start) >= SWITCH_RATIO * len(det.start)):
            return _finished(other, found.u)
    return _finished(det)


@dataclass
class _Lines:
    """A paint's mask (H, W) bool and, within its box (x0, y0, x1, y1), the line fits' weights,
    centre lines and junction zones (start: the zones' centroids, :func:`_zones`)."""

    mask: np.ndarray
    box: tuple
    strength: np.ndarray | None = None
    skel: np.ndarray | None = None
    start: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    zones: np.ndarray | None = None
    branches: np.ndarray | None = None


def _lines(image: np.ndarray, m: np.ndarray, region, learn: bool) -> _Lines:
    ridge = None
    if learn:
        m, ridge = learned_paint_mask(image, m, region=region)
    H, W = m.shape
    ys, xs = np.nonzero(m)
    if len(xs) == 0:
        return _Lines(m, (0, 0, 0, 0))
    # work on the painted area's box only: thinning is the slow part
    pad = 12
    x0, x1 = max(0, xs.min() - pad), min(W, xs.max() + pad + 1)
    y0, y1 = max(0, ys.min() - pad), min(H, ys.max() + pad + 1)
    mc = m[y0:y1, x0:x1]
    im = np.asarray(image[y0:y1, x0:x1], dtype=np.float32)
    if ridge is not None:
        # the learned mask reaches out to a line's half-maximum edges; the line fits lean on
        # its centre, where the ridge is well above half
        strength = np.where(mc, np.maximum(ridge[y0:y1, x0:x1] - PaintModelOptions().half, 0.0) ** 2, 0.0)
    else:
        strength = np.where(mc, im[..., 2] - np.maximum(im[..., 0], im[..., 1]), 0.0)
    skc = skeleton(mc)
    return _Lines(m, (x0, y0, x1, y1), strength, skc, *_zones(skc, _MERGE_PX))


def _finished(ln: _Lines, paint_direction: np.ndarray | None = None) -> GridDetection:
    """The detection of a paint's lines: its junctions placed (:func:`junctions`) and linked."""
    m = ln.mask
    if ln.skel is None:
        z = np.zeros((0, 2))
        return GridDetection(z, np.zeros((0, 2), np.int64), np.zeros(0), m, np.zeros_like(m), np.zeros(0, bool),
                             paint_direction, np.zeros(0, bool))
    x0, y0, x1, y1 = ln.box
    pts, zones, branches, refined = _placed(ln.start, ln.zones, ln.branches, ln.strength, _FIT_PX)
    e, L = junction_graph(zones, branches, len(pts))
    sk = np.zeros_like(m)
    sk[y0:y1, x0:x1] = ln.skel
    return GridDetection(pts + np.array([x0, y0], dtype=np.float64), e, L, m, sk, refined, paint_direction,
                         _along_line(ln))


def _along_line(ln: _Lines) -> np.ndarray:
    """(J,) bool junction zones of ln that the spur cut (:func:`spurless`) takes away: no
    junction of the cut skeleton within a zone's merging reach of its centre."""
    from scipy.spatial import cKDTree

    if SPUR_WIDTHS <= 0 or len(ln.start) == 0:
        return np.zeros(len(ln.start), bool)
    x0, y0, x1, y1 = ln.box
    cut = _zones(spurless(ln.skel, ln.mask[y0:y1, x0:x1]), _MERGE_PX)[0]
    return cKDTree(cut).query(ln.start)[0] > _MERGE_PX + 1.0 if len(cut) else np.ones(len(ln.start), bool)
