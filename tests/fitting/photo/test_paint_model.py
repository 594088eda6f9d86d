"""The paint learned per photo: JPEG 4:2:0 lines found whole, other skins and paints, dark
areas that are not lines left out."""

import numpy as np
import pytest

from fitting.photo.grid_detect import detect_grid, paint_mask
from fitting.photo import paint_model
from fitting.photo.paint_model import PaintModelOptions, learned_paint_mask, line_width_px, thinned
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


def test_thinned_is_the_whole_images_thinning():
    """Thinning on the mask's box gives the same centre lines, also for lines on the image's edge."""
    import cv2

    rng = np.random.default_rng(0)
    for _ in range(40):
        H, W = (int(v) for v in rng.integers(20, 120, 2))
        m = np.zeros((H, W), np.uint8)
        for _ in range(int(rng.integers(1, 6))):
            a, b = tuple(int(v) for v in rng.integers(0, (W, H))), tuple(int(v) for v in rng.integers(0, (W, H)))
            cv2.line(m, a, b, 255, int(rng.integers(1, 6)))
        whole = cv2.ximgproc.thinning(m, thinningType=cv2.ximgproc.THINNING_GUOHALL) > 0
        np.testing.assert_array_equal(thinned(m > 0), whole)
    assert not thinned(np.zeros((5, 5), bool)).any()


@pytest.mark.parametrize("cores", ["all", "left half"])
def test_paint_learned_on_the_cores_box_is_the_whole_photos(cores, monkeypatch):
    """The paint is learned on the cores' box and a margin, with the same mask as on the
    whole photo; lines leading far from the cores (here the left half's horizontals) are
    found again on the whole photo."""
    lines, k = _lattice(off=300.0)
    img = jpeg_420(paint_lines(lines, (800, 700), width=2.0), 90)
    core = paint_mask(img)
    if cores == "left half":
        core[:, 420:] = False
    o = PaintModelOptions()
    r = int(np.ceil(1.5 * line_width_px(core)))
    whole_mask, whole_ridge = paint_model._learned_on(img, core, None, o, r)
    shapes = []
    learned_on = paint_model._learned_on
    monkeypatch.setattr(paint_model, "_learned_on", lambda im, *a: shapes.append(im.shape[:2]) or learned_on(im, *a))
    mask, ridge = paint_model._learned(img, core, None, o)
    np.testing.assert_array_equal(mask, whole_mask)
    np.testing.assert_array_equal(ridge[mask], whole_ridge[mask])
    assert np.prod(shapes[0]) < 0.5 * np.prod(img.shape[:2])
    assert shapes[1:] == ([] if cores == "all" else [img.shape[:2]])
