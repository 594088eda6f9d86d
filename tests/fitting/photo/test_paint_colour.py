"""A grid painted in a colour other than the default dark blue is found by its colour in the
photo: black, green, maroon or white lines on light and dark skin, JPEG 4:2:0, with shading
and dark areas that are not lines."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fitting.photo.grid_detect import detect_grid, other_paint
from fitting.photo.paint_colour import direction_cores, find_paint_direction
from helpers.painted_lines import PAINT, SKIN, jpeg_420, paint_lines

CASES = {
    "black on light skin": ((215.0, 165.0, 135.0), (12.0, 12.0, 14.0)),
    "green on medium skin": ((170.0, 115.0, 85.0), (15.0, 70.0, 25.0)),
    "maroon on pale skin": ((235.0, 200.0, 180.0), (80.0, 12.0, 25.0)),
    "white on dark skin": ((95.0, 62.0, 45.0), (235.0, 235.0, 228.0)),
}


def _photo(skin, paint, seed=0, size=330, step=30.0, off=25.0):
    """A lattice of 2 px lines on shaded skin with a dark 'hair' patch over a crossing and a
    wide dark band, as JPEG q90 4:2:0; returns the image and the lattice's inner crossings."""
    n = int((size - 2 * off) // step) + 1
    t = np.linspace(0, (n - 1) * step, 400) + off
    k = off + step * np.arange(n)
    lines = [np.stack([np.full_like(t, x), t], 1) for x in k] + [np.stack([t, np.full_like(t, y)], 1) for y in k]
    img = paint_lines(lines, (size, size), width=2.0, skin=skin, paint=paint, seed=seed).astype(np.float64)
    yy, xx = np.mgrid[0:size, 0:size] / size
    img *= (0.75 + 0.35 * xx + 0.1 * yy)[..., None]          # key light from one side
    hair = np.asarray(skin) * 0.25
    img[110:170, 110:170] = hair                             # hair over a crossing
    img[250:275, 20:size - 20] = hair                        # a wide dark band (a brow, a shadow)
    img = jpeg_420(np.clip(img, 0, 255).astype(np.uint8), 90)
    cross = np.stack(np.meshgrid(k[1:-1], k[1:-1]), -1).reshape(-1, 2)
    keep = ~(((cross[:, 0] > 100) & (cross[:, 0] < 180) & (cross[:, 1] > 100) & (cross[:, 1] < 180))
             | ((cross[:, 1] > 240) & (cross[:, 1] < 285)))
    return img, cross[keep]


@pytest.mark.parametrize("case", list(CASES))
def test_paint_direction_points_from_skin_to_paint(case):
    skin, paint = CASES[case]
    img, _ = _photo(skin, paint)
    found = find_paint_direction(img)
    d = np.subtract(paint, skin)
    cos = float(found.u @ d / np.linalg.norm(d))
    # over noise seeds 0-9 of the four cases: cos 0.845-0.971, crossings 82-85 (the lattice
    # has 81 inner crossings); bounds 0.7 and 60 leave a margin of 0.14 and a quarter
    assert cos >= 0.7, (case, found.u, cos)
    assert found.crossings >= 60


@pytest.mark.parametrize("case", list(CASES))
def test_grid_of_any_paint_is_detected(case):
    skin, paint = CASES[case]
    img, cross = _photo(skin, paint)
    everywhere = np.ones(img.shape[:2], bool)
    # the default paint test alone does not see these lines
    assert len(detect_grid(img).points) < 30
    det = detect_grid(img, paint_region=everywhere)
    d, _ = cKDTree(det.points).query(cross)
    # seeds 0-9: every crossing within 1.5 px, median 0.08-0.46 px (green the highest)
    assert (d < 1.5).mean() >= 0.9, (case, (d < 1.5).mean())
    assert np.median(d) <= 0.6


@pytest.mark.parametrize("case", list(CASES))
def test_cores_leave_wide_dark_areas_out(case):
    skin, paint = CASES[case]
    img, _ = _photo(skin, paint)
    core = direction_cores(img, find_paint_direction(img).u)
    assert core[118:162, 118:162].mean() <= 0.02            # inside the hair patch
    assert core[254:271, 40:290].mean() <= 0.02             # inside the band


def test_default_blue_paint_does_not_search():
    """The blue path is the product's default and stays exactly as it was: the search is
    only run when the default paint gives too few junctions."""
    img, _ = _photo(SKIN, PAINT)
    a = detect_grid(img)
    b = detect_grid(img, paint_region=np.ones(img.shape[:2], bool))
    assert len(a.points) >= 30
    np.testing.assert_array_equal(a.points, b.points)


def test_either_paint_can_be_asked_for():
    """A fit refused along one paint tries the other (fitting.photo.fit_photos): 'default' is
    the dark-blue test alone, 'found' the colour found, and other_paint names the one a
    detection was not taken along."""
    img, _ = _photo(*CASES["green on medium skin"])
    everywhere = np.ones(img.shape[:2], bool)
    auto = detect_grid(img, paint_region=everywhere)
    found = detect_grid(img, paint_region=everywhere, paint="found")
    default = detect_grid(img, paint_region=everywhere, paint="default")
    assert auto.paint_direction is not None and np.array_equal(auto.points, found.points)
    assert default.paint_direction is None and len(default.points) < 30
    assert other_paint(auto) == "default" and other_paint(default) == "found"
    blue, _ = _photo(SKIN, PAINT)
    assert detect_grid(blue, paint_region=everywhere, paint="found").paint_direction is not None
    with pytest.raises(ValueError, match="paint_region"):
        detect_grid(img, paint="found")
    with pytest.raises(ValueError, match="paint must be"):
        detect_grid(img, paint_region=everywhere, paint="blue")


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="image"):
        find_paint_direction(np.zeros((20, 20), np.uint8))
    with pytest.raises(ValueError, match="region"):
        find_paint_direction(np.zeros((20, 20, 3), np.uint8), np.ones((10, 10), bool))


def test_no_junction_is_kept_on_the_board():
    """The board's markers are black squares on white: their edges cross like painted lines.
    What falls in the board's area is dropped, with its links, and the rest keep theirs."""
    from fitting.photo.grid_detect import junctions_outside

    img, cross = _photo(*CASES["black on light skin"])
    det = detect_grid(img, paint_region=np.ones(img.shape[:2], bool))
    area = np.zeros(img.shape[:2], bool)
    area[:, :150] = True                                         # the board over the left half
    out = junctions_outside(det, area)
    left = det.points[:, 0] < 149.5
    assert left.sum() > 10 and np.array_equal(out.points, det.points[~left])
    assert len(out.edges) and out.edges.max() < len(out.points) and len(out.edge_px) == len(out.edges)
    # every link kept joins the same two junctions as before
    kept = np.flatnonzero(~left)
    before = {tuple(sorted(e)) for e in det.edges.tolist() if not left[e].any()}
    assert {tuple(sorted(kept[e])) for e in out.edges.tolist()} == before
    assert junctions_outside(det, np.zeros_like(area)) is det
