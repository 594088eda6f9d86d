"""The painted grid in a photo: paint mask -> skeleton -> junctions (sub-pixel) -> graph.

1. :func:`paint_mask`: the paint is a saturated dark blue on skin that is red-dominant, so a
   pixel is paint when its blueness (b - max(r, g)) stands out from the local skin's and its
   blue share of r + g + b is high; both are relative, so shading and blur matter little.
   Those are the lines' cores; :mod:`fitting.photo.paint_model` then learns this photo's
   paint against its skin from them and takes the whole lines (JPEG's half-resolution
   colour breaks thin lines into cores a fixed test cannot join).
2. :func:`skeleton`: ``cv2.ximgproc.thinning`` (Guo-Hall) to one-pixel centre lines.
3. :func:`junctions` (:mod:`fitting.photo.junctions`): skeleton pixels with >= 3 branches,
   merged and placed at the least-squares intersection of their branches' lines, sub-pixel.
4. :func:`junction_graph`: two junctions are linked when a skeleton branch joins them.
5. :func:`detect_grid`: the default dark blue's grid, or the grid of the paint found by its
   colour (:mod:`fitting.photo.paint_colour`) when that one clearly has more junctions, or
   the one the caller asks for (``paint``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from fitting.photo.checks import MIN_LABELLED
from fitting.photo.junctions import (FIT_PX, MERGE_PX, junction_graph, junction_zones, junctions, placed,
                                     ring_neighbours)
from fitting.photo.paint_colour import direction_cores, find_paint_direction
from fitting.photo.paint_model import PaintModelOptions, learned_paint_mask, thinned

__all__ = ["SPUR_WIDTHS", "GridDetection", "paint_mask", "skeleton", "spurless", "pruned", "junctions", "junction_graph",
           "detect_grid", "other_paint", "junctions_outside"]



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
    ring = ring_neighbours(skel).astype(np.int8)
    runs = ((ring == 0) & (np.roll(ring, -1, axis=0) == 1)).sum(axis=0)
    count = ring.sum(axis=0)
    return skel & (runs == 1) & (count <= 3)



SWITCH_RATIO = 1.5
"""The colour found replaces the default dark blue when its grid has this many times the
junctions: white paint on dark skin leaves dark skin between its lines that the blue test
takes for lines (issue 18's second renderer: 109 such junctions against 300-odd along the
white), while on blue paint the colour found is the blue, within a few junctions of it."""


def detect_grid(image: np.ndarray, region: np.ndarray | None = None, *, learn: bool = True,
                paint_region: np.ndarray | None = None, paint: str = "auto", **mask_options) -> GridDetection:
    """The grid of a photo (H, W, 3) uint8 RGB: junctions, graph, mask and skeleton.

    region : optional (H, W) bool where paint may be; mask_options go to :func:`paint_mask`
    learn  : grow the strict mask by the paint's colour learned from this photo
             (:mod:`fitting.photo.paint_model`), and weigh the line fits by its ridge
    paint_region : optional (H, W) bool the head (no board): the paint's colour is also
             looked for there (:mod:`fitting.photo.paint_colour`), and the grid taken along
             it when the default dark-blue paint gives fewer junctions than a fit needs, or
             SWITCH_RATIO times fewer than the colour found
    paint  : 'auto' (that choice), 'default' (the dark-blue test alone) or 'found' (the
             colour found in paint_region, which it needs): the paint :func:`other_paint`
             names, for a fit that tries the other one"""
    if paint not in ("auto", "default", "found"):
        raise ValueError(f"paint must be 'auto', 'default' or 'found', not {paint!r}")
    if paint == "found" and paint_region is None:
        raise ValueError("paint='found' looks for the paint's colour in paint_region: give one")
    if paint_region is None or paint == "default":
        return _finished(_lines(image, paint_mask(image, region=region, **mask_options), region, learn))
    found = find_paint_direction(image, paint_region)
    other = _lines(image, direction_cores(image, found.u, paint_region), region, learn)
    if paint == "found":
        return _finished(other, found.u)
    det = _lines(image, paint_mask(image, region=region, **mask_options), region, learn)
    # the two are compared by their junction count; only the paint taken has its junctions
    # placed, the line fits being the slowest step left
    if len(other.start) > len(det.start) and (len(det.start) < MIN_LABELLED
                                               or len(other.start) >= SWITCH_RATIO * len(det.start)):
        return _finished(other, found.u)
    return _finished(det)


def other_paint(det: GridDetection) -> str:
    """The ``paint`` of :func:`detect_grid` that det (GridDetection) was not taken along:
    'default' when its paint was found by its colour, else 'found'."""
    return "default" if det.paint_direction is not None else "found"


@dataclass
class _Lines:
    """A paint's mask (H, W) bool and, within its box (x0, y0, x1, y1), the line fits' weights,
    centre lines and junction zones (start: the zones' centroids, junction_zones)."""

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
    return _Lines(m, (x0, y0, x1, y1), strength, skc, *junction_zones(skc, MERGE_PX))


def _finished(ln: _Lines, paint_direction: np.ndarray | None = None) -> GridDetection:
    """The detection of a paint's lines: its junctions placed (:func:`junctions`) and linked."""
    m = ln.mask
    if ln.skel is None:
        z = np.zeros((0, 2))
        return GridDetection(z, np.zeros((0, 2), np.int64), np.zeros(0), m, np.zeros_like(m), np.zeros(0, bool),
                             paint_direction, np.zeros(0, bool))
    x0, y0, x1, y1 = ln.box
    pts, zones, branches, refined = placed(ln.start, ln.zones, ln.branches, ln.strength, FIT_PX)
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
    cut = junction_zones(spurless(ln.skel, ln.mask[y0:y1, x0:x1]), MERGE_PX)[0]
    return cKDTree(cut).query(ln.start)[0] > MERGE_PX + 1.0 if len(cut) else np.ones(len(ln.start), bool)
