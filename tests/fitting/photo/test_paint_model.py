"""The paint learned per photo: JPEG 4:2:0 lines found whole, other skins and paints, dark
areas that are not lines left out."""

import numpy as np
import pytest

from fitting.photo.grid_detect import detect_grid, paint_mask
from fitting.photo.paint_model import learned_paint_mask, line_width_px
from helpers.painted_lines import PAINT, SKIN, jpeg_420, paint_lines


def _lattice(n=9, step=30.0, off=25.0):
    t = np.linspace(0, (n - 1) * step, 400) + off
    k = off + step * np.arange(n)
    vert = [np.stack([np.full_like(t, x), t], 1) for x in k]
    horiz = [np.stack([t, np.full_like(t, y)], 1) for y in k]
    return vert + horiz, k


def _on_centres(mask, k, lo, hi):
    """Share of the lattice's centre-line pixels (between lines) that are in the mask."""
    ki = np.round(k).astype(int)
    cols = mask[lo:hi, ki]
    rows = mask[ki, lo:hi]
    return float(np.concatenate([cols.ravel(), rows.ravel()]).mean())


@pytest.mark.parametrize("skin,paint,width,quality", [
    (SKIN, PAINT, 2.0, 90), ((120.0, 80.0, 60.0), (20.0, 25.0, 70.0), 2.0, 90),
    ((235.0, 200.0, 180.0), (30.0, 40.0, 110.0), 1.6, 75)],
    ids=["light skin, q90", "dark skin, q90", "pale skin, lighter paint, 1.6 px, q75"])
def test_jpeg_lines_are_found_whole(skin, paint, width, quality):
    lines, k = _lattice()
    img = jpeg_420(paint_lines(lines, (290, 290), width=width, skin=skin, paint=paint), quality)
    core = paint_mask(img)
    mask, ridge = learned_paint_mask(img, core)
    # between the crossings, away from the image border
    got = _on_centres(mask, k, 30, 260)
    assert got >= 0.98, got
    assert _on_centres(core, k, 30, 260) <= got
    # lines stay lines: about as wide as painted plus the half-maximum blur, not swollen
    assert 1.5 <= line_width_px(mask) <= 4.0


def test_dark_areas_that_are_not_lines_stay_out():
    """Hair or a nostril touching a line is dark too, but wider than any line: its inside is
    not paint, and a dark spot touching no line is not either."""
    lines, k = _lattice()
    img = paint_lines(lines, (290, 290), width=2.0).astype(np.float64)
    img[100:160, 100:160] = (60.0, 40.0, 30.0)              # hair across a line crossing
    img[200:215, 40:50] = (60.0, 40.0, 30.0)                 # a dark spot between lines
    img = jpeg_420(np.clip(img, 0, 255).astype(np.uint8), 90)
    mask, _ = learned_paint_mask(img, paint_mask(img))
    assert not mask[110:150, 110:150].any()
    assert not mask[202:213, 42:48].any()


def test_detect_grid_finds_jpeg_junctions():
    lines, k = _lattice()
    img = jpeg_420(paint_lines(lines, (290, 290), width=2.0), 75)
    det = detect_grid(img)
    crossings = np.stack(np.meshgrid(k[1:-1], k[1:-1]), -1).reshape(-1, 2)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(det.points).query(crossings)
    assert (d < 1.5).mean() >= 0.95
    assert np.median(d) <= 0.5


def test_the_edge_of_a_blue_shirt_is_no_line():
    """A purple shirt's edge against the skin passes the strict colour test (it compares a
    pixel with its neighbourhood's mean) but is a step, not a ridge: the cores there are
    dropped and the paint learned again without them (seed 2 with a shirt, the issue's case,
    had 38 extra junctions on its shirt's edge and was refused)."""
    lines, k = _lattice()
    img = paint_lines(lines, (290, 290), width=2.0).astype(np.float64)
    img[232:, :] = (95.0, 55.0, 165.0)                           # the shirt, lines hidden under it
    img = jpeg_420(np.clip(img, 0, 255).astype(np.uint8), 90)
    mask, _ = learned_paint_mask(img, paint_mask(img))
    edge = mask[226:240]
    between = np.ones(290, bool)
    for x in np.round(k).astype(int):
        between[max(0, x - 4):x + 5] = False                      # away from the lattice's columns
    assert edge[:, between].mean() <= 0.02, edge[:, between].mean()
    # the lines above the shirt are still found whole
    ki = np.round(k).astype(int)
    above = np.concatenate([mask[30:200, ki].ravel(), mask[ki[ki < 200], 30:260].ravel()])
    assert above.mean() >= 0.98, above.mean()
