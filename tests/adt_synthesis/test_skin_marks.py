"""Dark marks on the skin (painted dots) are found on a coloured scan where they are, followed
to the capture, and slide the skin there; marks that did not move, or no marks, leave it.

A gently curved 120 x 120 mm sheet facing +z, dots painted about 10 mm apart
(helpers.skin_textures, "dotted"); the capture is the same surface with its skin slid
sideways by a smooth bump (the geometry says nothing), sampled by other random points than
the neutral scan.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from adt_synthesis.skin_marks import MarkOptions, attach_marks, find_marks, mark_slide
from helpers.skin_textures import skin_texture
from helpers.sliding_sheet import onto_sheet, scan_of, sheet, slide

SLIDE_MM = 3.0


@pytest.fixture(scope="module")
def dotted():
    V, F = sheet()
    return V, F, skin_texture(V, F, "dotted", seed=3)


def _run(dotted, moved: bool = True):
    V, F, tex = dotted
    neutral_points, neutral_colors = scan_of(V, F, tex, seed=1)
    P, C = scan_of(V, F, tex, seed=2, slide_mm=SLIDE_MM if moved else 0.0)
    attached = attach_marks(V, F, find_marks(neutral_points, neutral_colors))
    still = (np.abs(V[:, 0]) > 57) | (np.abs(V[:, 1]) > 57)     # the sheet's rim held
    return mark_slide(V, F, attached, find_marks(P, C), still, onto_sheet)


def test_painted_dots_are_found_where_they_are_painted(dotted):
    V, F, tex = dotted
    P, C = scan_of(V, F, tex, seed=1)
    found = find_marks(P, C)
    inside = tex.spots[np.all(np.abs(tex.spots[:, :2]) < 55.0, axis=1)]
    d, j = cKDTree(tex.spots).query(found)
    # over dot textures 0-7: 85-94 found for the 70-77 inside the margin (the others lie in
    # it), each once; 0.21-0.28 mm median from the paint, at most 0.92-1.53 mm
    assert len(found) >= len(inside) and len(np.unique(j)) == len(found)
    assert np.median(d) < 0.35 and d.max() < 2.0


def test_plain_skin_has_no_marks(dotted):
    V, F, _ = dotted
    P, C = scan_of(V, F, skin_texture(V, F, "plain", seed=3), seed=1)
    assert len(find_marks(P, C)) == 0


def test_a_mark_at_the_scan_border_is_left_out(dotted):
    V, F, tex = dotted
    P, C = scan_of(V, F, tex, seed=1)
    rim = P[np.abs(P[:, 0]) > 57.0]            # the border points of the scan's left and right edges
    found = find_marks(P, C, rim)
    _, j = cKDTree(tex.spots).query(found)
    assert np.all(np.abs(tex.spots[j, 0]) < 55.0)               # none whose edge nears the rim
    assert len(found) >= 0.8 * len(find_marks(P, C))            # the others stay


def test_colours_must_match_the_points():
    with pytest.raises(ValueError, match="colours for"):
        find_marks(np.zeros((10, 3)), np.zeros((9, 3)))


def test_skin_slid_along_the_surface_is_followed_by_its_dots(dotted):
    V = dotted[0]
    Y, info = _run(dotted)
    truth = slide(V, SLIDE_MM)
    moving = np.linalg.norm(truth, axis=1) > 1.0
    before = np.linalg.norm(truth[moving], axis=1).mean()
    after = np.linalg.norm((Y - V - truth)[moving], axis=1).mean()
    # over dot textures 0-7: 9-16 dots moved in the first round, the sliding skin 1.82 mm off
    # before and 0.34-0.62 after; the still skin moved 0.001-0.007 mm
    assert info["rounds_kept"] >= 1 and info["significant"][0] >= 5
    assert after < 0.45 * before, (before, after)
    # the skin that did not move stays (the field reaches no farther than the dots' spacing)
    assert np.linalg.norm((Y - V)[np.linalg.norm(truth, axis=1) < 0.05], axis=1).mean() < 0.05


def test_dots_that_did_not_move_leave_the_skin_where_it_was(dotted):
    V = dotted[0]
    Y, info = _run(dotted, moved=False)
    assert info["rounds_kept"] == 0 and np.array_equal(Y, V)


def test_the_slide_needs_enough_matched_marks(dotted):
    V, F, tex = dotted
    Y, info = mark_slide(V, F, attach_marks(V, F, tex.spots[:3]), tex.spots[:3], np.zeros(len(V), bool),
                         onto_sheet, MarkOptions())
    assert info["rounds_kept"] == 0 and info["matched"] == [3]
