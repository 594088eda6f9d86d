"""The photo fit's own checks (fitting.photo.checks): a labelling that takes up too few
junctions is refused, naming the photo."""

import numpy as np
import pytest

from fitting.photo.checks import MIN_COVER, MIN_VIEW_COVER, check_labelling
from headmodel.errors import InputError


def _labels(n, k):
    return np.where(np.arange(n) < k, 1, -1)


def test_a_labelling_that_covers_well_passes_and_reports_its_shares():
    out = check_labelling({"front": _labels(300, 190), "side": _labels(170, 80)}, {"front": 300, "side": 170},
                          {"front": "front.png", "side": "side.png"}, 1)
    assert out["labelled_share_front"] == pytest.approx(190 / 300, abs=1e-3)
    assert out["labelled_share_all"] == pytest.approx(270 / 470, abs=1e-3)


def test_seed_8_from_its_wrong_start_is_refused_naming_the_side_photo():
    # what seed 8 left before the outline fit learned the pitch: 135 of 304 front and 45 of
    # 169 side junctions labelled (64 % / 20 % of them right)
    labels = {"front": _labels(304, 135), "side": _labels(169, 45)}
    with pytest.raises(InputError, match=r"side\.png: the grid could not be matched reliably.*27%.*4 start"):
        check_labelling(labels, {"front": 304, "side": 169}, {"front": "front.png", "side": "side.png"}, 4)


def test_one_photo_that_labels_too_little_is_named_even_when_the_total_passes():
    n = {"front": 300, "side": 170}
    k_side = int(0.9 * MIN_VIEW_COVER * 170)
    k_front = int(np.ceil(MIN_COVER * 470)) - k_side + 5
    with pytest.raises(InputError, match=r"side\.png"):
        check_labelling({"front": _labels(300, k_front), "side": _labels(170, k_side)}, n,
                        {"front": "front.png", "side": "side.png"}, 1)
    # without file names the view is named
    with pytest.raises(InputError, match="side photo"):
        check_labelling({"front": _labels(300, k_front), "side": _labels(170, k_side)}, n, None, 1)


def test_junctions_along_a_line_do_not_count_in_the_cover():
    """A spur's branch point (grid_detect.GridDetection.along_line) is no crossing a label
    could explain: left out of both sides of the share, a labelling refused over all
    junctions at 40 % passes at 44 %, and a label on such a junction does not count."""
    n = {"front": 300, "side": 170}
    labels = {"front": _labels(300, 120), "side": _labels(170, 68)}          # 40 % of 470
    with pytest.raises(InputError, match="40% of both"):
        check_labelling(labels, n, None, 1)
    # 30 unlabelled front junctions and 10 side ones lie along lines
    counted = {"front": np.arange(300) < 270, "side": np.arange(170) < 160}
    out = check_labelling(labels, {v: int(c.sum()) for v, c in counted.items()}, None, 1, counted=counted)
    assert out["labelled_share_all"] == pytest.approx(188 / 430, abs=1e-3)
    # the labels themselves on along-line junctions: not counted either
    on_lines = {"front": ~(np.arange(300) < 120), "side": ~(np.arange(170) < 68)}
    with pytest.raises(InputError, match="0% of this photo"):
        check_labelling(labels, {"front": 180, "side": 102}, None, 1, counted=on_lines)


def test_a_face_far_off_the_outline_is_refused_naming_the_photo():
    from fitting.photo.checks import MAX_OUTLINE_PX, check_outline

    ok = {"front": {"median": 0.2, "n": 40}, "side": {"median": 0.2, "n": 170}}
    check_outline(ok, {"front": "front.png", "side": "side.png"})
    # seed 6 without the outline term: its grid a column off, the face 16.6 px off the front outline
    bad = {"front": {"median": 16.6, "n": 30}, "side": {"median": 3.4, "n": 150}}
    with pytest.raises(InputError, match=r"front\.png: the fitted face lies 16\.6 px"):
        check_outline(bad, {"front": "front.png", "side": "side.png"})
    # too few contour points to judge, or none
    check_outline({"front": {"median": 2 * MAX_OUTLINE_PX, "n": 3}, "side": {"median": None, "n": 0}}, None)
