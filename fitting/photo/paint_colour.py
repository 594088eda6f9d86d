"""The paint's colour found in the photo itself, for paint that is not the default dark blue.

The fixed test of :func:`fitting.photo.grid_detect.paint_mask` knows one paint: dark blue on
red-dominant skin.  A person may paint the grid in black eyeliner, green or white face paint;
what every such paint shares is that its lines are *thin ridges* of one colour direction
against the skin around them, crossing each other hundreds of times.  So the photo is scored
along a set of unit directions u in RGB (both signs: darker, lighter, bluer, greener...),
each score's narrow ridges are taken (the score less its grey-level opening by a small disc:
a top-hat, which drops wide areas such as hair, nostrils, shadows and the board's squares),
and the direction whose ridges cross most often (skeleton branch points) is the paint's.
Its strict ridges are the cores that :mod:`fitting.photo.paint_model` then grows into whole
lines with the colour it learns from them, exactly as for blue.

Nothing here is tuned to a colour: the only constants are geometric (the line width the
top-hat keeps, the speck size) and relative (a ridge pixel must stand out from the photo's
own ridge noise and reach a fraction of its strongest lines).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fitting.photo.paint_model import thinned

__all__ = ["PaintSearchOptions", "PaintDirection", "find_paint_direction", "direction_cores"]


@dataclass(frozen=True)
class PaintSearchOptions:
    """directions: unit RGB directions tried (a Fibonacci sphere: about 30 deg apart);
    scale: the search runs on the photo shrunk by this factor (colour is stored at half
    resolution in JPEG 4:2:0 anyway);
    tophat_px: disc radius of the top-hat at full resolution (lines up to about twice this
    wide are kept; the README asks for 1.5 mm lines, 3-6 px in a photo as it advises);
    keep: a ridge pixel needs this fraction of the ridge's 99.5th percentile ...
    noise: ... and this many robust standard deviations of the ridge;
    min_area: specks smaller than this (px at search scale) are no line;
    seen: directions with this share of the most crossings see the network; the clearest
    of them is the paint's."""

    directions: int = 48
    scale: int = 2
    tophat_px: int = 8
    keep: float = 0.4
    noise: float = 4.0
    min_area: int = 30
    seen: float = 0.8


@dataclass(frozen=True)
class PaintDirection:
    """u (3,) float64 unit RGB direction from skin to paint; crossings: branch points of its
    ridges' skeleton; clarity: its lines' median ridge over the ridge noise."""

    u: np.ndarray
    crossings: int
    clarity: float


def _sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0 ** 0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _ridges(score: np.ndarray, radius: int) -> np.ndarray:
    import cv2

    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return score - cv2.morphologyEx(score, cv2.MORPH_OPEN, disc)


def _noise(ridge: np.ndarray, region: np.ndarray | None) -> tuple[float, float]:
    """(median, robust standard deviation) of the ridge over the region: its noise level."""
    r = ridge[region] if region is not None else ridge.ravel()
    med = float(np.median(r))
    return med, 1.4826 * float(np.median(np.abs(r - med)))


def _line_mask(ridge: np.ndarray, region: np.ndarray | None, o: PaintSearchOptions,
               noise: tuple[float, float]) -> np.ndarray:
    import cv2

    med, sigma = noise
    r = ridge[region] if region is not None else ridge.ravel()
    m = ridge > max(o.keep * float(np.percentile(r, 99.5)), med + o.noise * sigma)
    if region is not None:
        m &= region
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
    big = stats[:, cv2.CC_STAT_AREA] >= o.min_area
    big[0] = False
    return big[lab]


def _clarity(ridge: np.ndarray, mask: np.ndarray, noise: tuple[float, float]) -> float:
    """The lines' median ridge over the ridge's robust noise."""
    if not mask.any():
        return 0.0
    med, sigma = noise
    return (float(np.median(ridge[mask])) - med) / max(sigma, 1e-6)


def _crossings(mask: np.ndarray) -> int:
    """Branch points of the mask's one-pixel skeleton, those within 2 px counted once."""
    import cv2

    skel = thinned(mask)
    nb = cv2.filter2D(skel.astype(np.uint8), -1, np.ones((3, 3), np.float32), borderType=cv2.BORDER_CONSTANT)
    branch = skel & (nb >= 4)                     # itself and three or more neighbours
    grown = cv2.dilate(branch.astype(np.uint8), np.ones((5, 5), np.uint8))
    return int(cv2.connectedComponents(grown, connectivity=8)[0] - 1)


def find_paint_direction(image: np.ndarray, region: np.ndarray | None = None, *,
                         options: PaintSearchOptions = PaintSearchOptions()) -> PaintDirection:
    """The colour direction along which ``image`` (H, W, 3) uint8 RGB shows the most line
    crossings.  region : optional (H, W) bool where paint may be (e.g. not the board)."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"need an (H, W, 3) image, got {image.shape}")
    if region is not None and region.shape != image.shape[:2]:
        raise ValueError(f"region {region.shape} does not match the image {image.shape[:2]}")
    box = _box(region, image.shape[:2])
    return _search(image[box], None if region is None else region[box], options)


def _box(region: np.ndarray | None, shape) -> tuple[slice, slice]:
    """The region's bounding box (all of ``shape`` without one): the head is a sixth of a
    photo, and the search's cost is per pixel."""
    if region is None or not region.any():
        return slice(0, shape[0]), slice(0, shape[1])
    ys, xs = np.nonzero(region)
    return slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1)


def _search(image, region, o: PaintSearchOptions) -> PaintDirection:
    import cv2

    s = max(int(o.scale), 1)
    H, W = image.shape[:2]
    small = cv2.resize(image, (W // s, H // s), interpolation=cv2.INTER_AREA).astype(np.float32)
    reg = None if region is None else cv2.resize(region.astype(np.uint8), (W // s, H // s),
                                                 interpolation=cv2.INTER_NEAREST) > 0
    radius = max(int(round(o.tophat_px / s)), 1)
    dirs = _sphere(o.directions)
    counts, clarity = np.zeros(len(dirs), int), np.zeros(len(dirs))
    for k, u in enumerate(dirs):
        ridge = _ridges(small @ u.astype(np.float32), radius)
        noise = _noise(ridge, reg)
        m = _line_mask(ridge, reg, o, noise)
        counts[k] = _crossings(m)
        clarity[k] = _clarity(ridge, m, noise)
    # every direction with a share of darkening sees dark paint's network, so the count
    # alone only says which directions see it; of those, the paint's colour is the one its
    # lines stand out along most clearly from the ridge noise
    seen = counts >= o.seen * counts.max()
    best = int(np.flatnonzero(seen)[np.argmax(clarity[seen])])
    return PaintDirection(dirs[best], int(counts[best]), float(clarity[best]))


def direction_cores(image: np.ndarray, u: np.ndarray, region: np.ndarray | None = None, *,
                    options: PaintSearchOptions = PaintSearchOptions()) -> np.ndarray:
    """(H, W) bool the strict line pixels of ``image`` (H, W, 3) uint8 along the paint
    direction ``u`` (3,): the cores :func:`fitting.photo.paint_model.learned_paint_mask`
    grows from."""
    image = np.asarray(image)
    u = np.asarray(u, np.float64).reshape(3)
    box = _box(region, image.shape[:2])
    score = image[box].astype(np.float32) @ (u / np.linalg.norm(u)).astype(np.float32)
    ridge = _ridges(score, max(int(options.tophat_px), 1))
    reg = None if region is None else region[box]
    out = np.zeros(image.shape[:2], bool)
    out[box] = _line_mask(ridge, reg, options, _noise(ridge, reg))
    return out
