"""The skeleton's spurs: a bump on a painted line thins to a short branch, whose branch point
is a junction along one line, not a crossing of two (fitting.photo.grid_detect.pruned)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fitting.photo import grid_detect
from fitting.photo.grid_detect import detect_grid, pruned, skeleton, spurless
from helpers.painted_lines import jpeg_420, paint_lines


def _plus(spur: int, arm: int = 20) -> np.ndarray:
    """A one-pixel '+' of arms ``arm`` long, with a branch ``spur`` px long off its right arm."""
    s = np.zeros((60, 60), bool)
    s[30, 30 - arm:30 + arm + 1] = True
    s[30 - arm:30 + arm + 1, 30] = True
    if spur:
        s[31:31 + spur, 42] = True
    return s


def _junction_count(skel: np.ndarray) -> int:
    return len(grid_detect.junctions(skel, skel.astype(float))[0])


def test_a_short_branch_is_cut_and_the_crossing_stays():
    s = _plus(spur=3)
    assert _junction_count(s) == 2
    p = pruned(s, 5.0)
    assert _junction_count(p) == 1
    assert (s & ~p).sum() == 3                     # the spur's pixels, nothing of the arms
    assert p[30, 10] and p[30, 50] and p[10, 30] and p[50, 30]


def test_a_branch_longer_than_the_cut_is_a_line():
    s = _plus(spur=8)
    assert np.array_equal(pruned(s, 5.0), s)


def test_a_crossing_arm_that_ends_short_of_the_cut_goes_with_its_junction():
    """A T-crossing whose stem ends within the cut (paint stopping under hair): a bend of
    the bar is left, the bar whole."""
    s = np.zeros((40, 60), bool)
    s[20, 5:55] = True
    s[21:24, 30] = True
    p = pruned(s, 5.0)
    assert p[20, 5:55].all() and not p[21:24, 30].any()


def _bumpy_lattice(seed: int, n: int = 8, step: float = 32.0, off: float = 24.0):
    """A lattice of lines 4 px wide with blobs on them between the crossings (a hand's
    uneven stroke), and the crossings (k, 2)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, (n - 1) * step, 400) + off
    k = off + step * np.arange(n)
    lines = [np.stack([np.full_like(t, x), t], 1) for x in k] + [np.stack([t, np.full_like(t, y)], 1) for y in k]
    blobs = []
    for p in lines:
        for s in rng.uniform(0.15, 0.85, 3):
            c = p[int(s * (len(p) - 1))]
            # a short stroke across the line, one side: 2-4 px out of the line's edge
            d = rng.choice([-1.0, 1.0]) * rng.uniform(4.0, 6.0)
            u = np.array([1.0, 0.0]) if p[0, 0] == p[-1, 0] else np.array([0.0, 1.0])
            blobs.append(np.stack([c, c + d * u]))
    size = (int(off * 2 + step * (n - 1)), int(off * 2 + step * (n - 1)))
    img = paint_lines(lines, size, width=4.0, seed=seed)
    img = np.minimum(img, paint_lines(blobs, size, width=2.5, seed=seed + 1))
    return jpeg_420(img, 90), np.stack(np.meshgrid(k, k), -1).reshape(-1, 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bumps_on_the_lines_are_junctions_along_a_line(seed, monkeypatch):
    img, crossings = _bumpy_lattice(seed)
    det = detect_grid(img)
    off = cKDTree(crossings).query(det.points)[0] > 3
    # the bumps make junctions of their own (the case is one); the cut tells most of them,
    # and no crossing, as along a line
    assert off.sum() >= 10, off.sum()
    assert det.along_line[off].mean() >= 0.75, (det.along_line[off].sum(), off.sum())
    assert det.along_line[~off].sum() <= 1, det.along_line[~off].sum()
    monkeypatch.setattr(grid_detect, "SPUR_WIDTHS", 0.0)
    assert not detect_grid(img).along_line.any()


def test_the_cut_is_by_the_lines_width():
    """The cut is spur_widths times the mask's own line width, so a bump on a wide line is
    cut and the same length of line on a thin one is not taken for a bump."""
    m = np.zeros((80, 80), bool)
    m[38:43, 5:75] = True                      # a line 5 px wide
    m[43:47, 40:42] = True                     # a bump 4 px out of its edge
    s = skeleton(m)
    assert s[43:47].sum() > 0                  # the whole skeleton keeps the bump's spur
    assert spurless(s, m, 1.0)[43:47].sum() == 0
    assert np.array_equal(spurless(s, m, 0.0), s)
    thin = np.zeros((80, 80), bool)
    thin[40, 5:75] = True
    thin[41:45, 40] = True                     # 4 px of line off a 1-px line: a line, kept
    assert np.array_equal(spurless(skeleton(thin, min_area=1), thin, 1.0)[41:45], thin[41:45])


def test_the_photos_centre_lines_keep_the_spurs():
    """GridDetection.skel, which the pose's chamfer and the evidence measure against, is the
    whole skeleton; only the junctions are found without the spurs."""
    img, _ = _bumpy_lattice(0)
    det = detect_grid(img)
    assert np.array_equal(det.skel, skeleton(det.mask))
    assert not np.array_equal(spurless(det.skel, det.mask, 1.0), det.skel)
