"""The paint of one photo learned from the photo itself: its colour against the skin around it.

A fixed colour test (:func:`fitting.photo.grid_detect.paint_mask`) finds the cores of the
lines, but a camera's JPEG stores colour at half resolution (4:2:0): a line 2-3 px wide
keeps its darkness and loses much of its hue, so the test breaks it into fragments.  Here
those cores are the paint's sample and the skin a few pixels beside them the skin's; the
colour direction that separates the two best (Fisher's discriminant over their covariances,
so it leans on whichever of brightness and hue is the cleaner cue in this photo) scores
every pixel (skin 0, paint 1).  Lines are the narrow ridges of that score: the score less
its grey-level opening by a disc a few line widths across (a top-hat), so shading and wide
dark areas (hair, nostrils, the board) fall away while lines of the expected width stay.
A pixel is paint when its ridge reaches half the paint-skin difference (the half-maximum
edge of a line) and it is connected to a core: hysteresis from the strict test, so nothing
is found where no paint was seen at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PaintModelOptions", "learned_paint_mask", "line_width_px", "thinned"]


@dataclass(frozen=True)
class PaintModelOptions:
    """ring_px: (inner, outer) distance of the skin sample from the cores, px;
    half: the ridge a pixel needs, in units of the paint-skin difference (a half-maximum:
    the width a line is measured at);
    min_core_px: fewer core pixels than this learn nothing (the cores are returned);
    samples: at most this many pixels per class for the statistics;
    core_ridge: a core must itself reach this ridge: the strict test compares a pixel with
    its neighbourhood's mean, which a step edge (a shirt against the wall) passes too, while
    its top-hat is near 0 (shirt edges 0.03-0.15 at their 5th-75th percentile, line cores
    0.2-0.56 at their 1st: docs/photo_study.md, "Clothing");
    relearn: when over this share of the cores were such edges, the paint is learned again
    without them."""

    ring_px: tuple[int, int] = (3, 8)
    half: float = 0.5
    min_core_px: int = 200
    samples: int = 40000
    core_ridge: float = 0.25
    relearn: float = 0.05


def thinned(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool the Guo-Hall centre lines of ``mask`` (H, W) bool, as
    ``cv2.ximgproc.thinning`` gives them on the whole image.  Its cost is per pixel of the
    image and it leaves the image's edge as it is, so it runs on the mask's box and a pixel of
    blank around it: the lines are the same, a head's grid is a sixth of a photo."""
    import cv2

    out = np.zeros(mask.shape, bool)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if len(rows) == 0:
        return out
    box = (slice(max(rows[0] - 1, 0), rows[-1] + 2), slice(max(cols[0] - 1, 0), cols[-1] + 2))
    out[box] = cv2.ximgproc.thinning(mask[box].astype(np.uint8) * 255, thinningType=cv2.ximgproc.THINNING_GUOHALL) > 0
    return out


def line_width_px(core: np.ndarray) -> float:
    """Mean width, px, of the lines in a mask (H, W) bool: its area over its centre lines' length."""
    return float(core.sum()) / max(float(thinned(core).sum()), 1.0)


def _ring(core: np.ndarray, inner: int, outer: int) -> np.ndarray:
    import cv2

    def grow(r):
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.dilate(core.astype(np.uint8), k) > 0

    return grow(outer) & ~grow(inner)


def _sample(X: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return X if len(X) <= n else X[rng.choice(len(X), n, replace=False)]


def learned_paint_mask(image: np.ndarray, core: np.ndarray, *, region: np.ndarray | None = None,
                       options: PaintModelOptions = PaintModelOptions()):
    """Paint pixels of ``image`` (H, W, 3) uint8 RGB grown from ``core`` (H, W) bool, the
    pixels a strict colour test is sure of.

    region : optional (H, W) bool where paint may be
    returns mask (H, W) bool (the cores included) and ridge (H, W) float32: the paint score's
    top-hat in units of the paint-skin difference (0 on skin, about 1 on a line's centre),
    computed around the cores only (0 well away from their box)
    """
    image = np.asarray(image)
    core = np.asarray(core, bool)
    if image.ndim != 3 or image.shape[2] != 3 or core.shape != image.shape[:2]:
        raise ValueError(f"need an (H, W, 3) image and an (H, W) core, got {image.shape} and {core.shape}")
    if region is not None:
        core = core & region
    if core.sum() < options.min_core_px:
        return core, core.astype(np.float32)
    mask, ridge = _learned(image, core, region, options)
    lines = core & (ridge > options.core_ridge)
    if core.sum() - lines.sum() > options.relearn * core.sum() and lines.sum() >= options.min_core_px:
        mask, ridge = _learned(image, lines, region, options)
    return mask, ridge


_LIGHT_PX = 31
"""Window, px, of the local light a line's ridge is compared with."""


def _learned(image, core, region, o: PaintModelOptions):
    """(mask, ridge) of :func:`learned_paint_mask` for ``core`` (at least one pixel), computed
    on the cores' box and a margin: its cost is per pixel, the head is a sixth of a photo.

    A pixel's ridge depends on the photo within max(2 r, 15) px of it (the top-hat's opening,
    the local light's window), so the box's outer band that wide may differ from the whole
    photo's; a mask reaching into the band or next to it (a line leading far off the cores,
    hair that passes for one) is found again on the whole photo, so the mask is always the
    whole photo's.  The margin is three such bands: room for the lines to grow past the cores."""
    r = int(np.ceil(1.5 * line_width_px(core)))
    edge = max(2 * r, _LIGHT_PX // 2) + 1
    H, W = core.shape
    rows, cols = np.flatnonzero(core.any(axis=1)), np.flatnonzero(core.any(axis=0))
    y0, y1 = max(rows[0] - 3 * edge, 0), min(rows[-1] + 3 * edge + 1, H)
    x0, x1 = max(cols[0] - 3 * edge, 0), min(cols[-1] + 3 * edge + 1, W)
    box = (slice(y0, y1), slice(x0, x1))
    m, rg = _learned_on(image[box], core[box], None if region is None else region[box], o, r)
    near = ((y0 > 0 and m[:edge].any()) or (y1 < H and m[-edge:].any())
            or (x0 > 0 and m[:, :edge].any()) or (x1 < W and m[:, -edge:].any()))
    if near:
        return _learned_on(image, core, region, o, r)
    mask, ridge = np.zeros((H, W), bool), np.zeros((H, W), np.float32)
    mask[box], ridge[box] = m, rg
    return mask, ridge


def _learned_on(image, core, region, o: PaintModelOptions, r: int):
    import cv2

    im = image.astype(np.float32)
    ring = _ring(core, *o.ring_px)
    if region is not None:
        ring &= region
    if ring.sum() < o.min_core_px:            # no skin beside the paint to learn from
        return core, core.astype(np.float32)
    rng = np.random.default_rng(0)            # fixed: the same photo gives the same mask
    P = _sample(im[core], o.samples, rng).astype(np.float64)
    S = _sample(im[ring], o.samples, rng).astype(np.float64)
    mp, ms = P.mean(axis=0), S.mean(axis=0)
    Sw = np.cov(P.T) + np.cov(S.T)
    w = np.linalg.solve(Sw + 1e-3 * np.trace(Sw) * np.eye(3), mp - ms)
    w /= max(float((mp - ms) @ w), 1e-9)      # skin 0, paint 1 along w
    score = ((im - ms.astype(np.float32)) @ w.astype(np.float32)).astype(np.float32)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    ridge = score - cv2.morphologyEx(score, cv2.MORPH_OPEN, disc)
    # in shade the paint-skin difference shrinks with the light: compare like with like
    luma = (im[..., 0] + im[..., 1] + im[..., 2]) / np.float32(3)     # im.mean(axis=2), bit for bit, 9x faster
    light = cv2.blur(luma, (_LIGHT_PX, _LIGHT_PX))
    ref = float(np.median(luma[ring]))
    # bounded: in deep shadow or glare the ratio tells more about the light than the paint
    ridge *= np.clip(ref / np.maximum(light, 1.0), 0.5, 3.0).astype(np.float32)
    cand = (ridge > o.half) | core
    if region is not None:
        cand &= region
    n, lab = cv2.connectedComponents(cand.astype(np.uint8), connectivity=8)
    touched = np.zeros(n, bool)
    touched[np.unique(lab[core])] = True
    touched[0] = False
    return touched[lab], ridge
