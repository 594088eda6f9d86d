"""The photo fit's confidence (fitting.photo.evidence, checks.check_confidence): a fit whose
grid is partly matched a row off is refused with one line naming the photo, a right one is
accepted and reports its headroom.  Figures from docs/photo_study.md ("File formats")."""

import imageio.v3 as iio
import numpy as np
import pytest

from fitting.photo.checks import MAX_OFF_PAINT, MAX_SQUEEZED, check_confidence
from fitting.photo.evidence import SQUEEZE_RATIO, squeezed_chains
from fitting.photo.pose import grid_model
from headmodel.errors import InputError

NAMES = {"front": "front.png", "side": "side.png"}


def _squeezed(share, view="front"):
    return {"share": share, "chains": int(round(share * 1630)), "view": view}


def test_a_right_fit_passes_and_reports_its_headroom():
    # seed 1 (PNG): front 0.018, side 0.005 of the judged lines off the paint, none squeezed
    out = check_confidence({"front": {"share": 0.018, "chains": 460}, "side": {"share": 0.005, "chains": 190}},
                           _squeezed(0.0), NAMES)
    assert out["headroom"] == pytest.approx(1 - 0.018 / MAX_OFF_PAINT["front"], abs=1e-3)
    assert 0 < out["headroom"] < 1


def test_lines_off_the_paint_are_refused_in_one_line_naming_the_photo_the_figure_and_the_bound():
    # seed 13 (PNG): its forehead labelled a row up, 8.7 % of the front lines off the paint
    off = {"front": {"share": 0.087, "chains": 460}, "side": {"share": 0.02, "chains": 190}}
    with pytest.raises(InputError) as e:
        check_confidence(off, _squeezed(0.0012), NAMES)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith("front.png: 8.7% of the fitted grid's 460 lines")
    assert f"at most {MAX_OFF_PAINT['front']:.0%}" in msg


def test_a_squeezed_patch_is_refused_naming_the_photo_that_labels_it():
    # seed 14 (PNG): its upper lip labelled a row off, 1.5 % of the chains squeezed
    off = {"front": {"share": 0.03, "chains": 460}, "side": {"share": 0.02, "chains": 190}}
    with pytest.raises(InputError, match=rf"^front\.png: 1\.5% .* squeezed .*at most {MAX_SQUEEZED:.1%}"):
        check_confidence(off, _squeezed(0.015), NAMES)


def test_a_chain_shorter_than_its_share_of_the_generic_heads_is_squeezed():
    # a 6 x 6 lattice (inner and border vertices are grid nodes, the corners chain middles)
    n = 6
    ij = np.array([(i, j) for i in range(n) for j in range(n)])
    idx = {tuple(p): k for k, p in enumerate(ij.tolist())}
    edges = [(idx[(i, j)], idx[(i + 1, j)]) for i in range(n - 1) for j in range(n)]
    edges += [(idx[(i, j)], idx[(i, j + 1)]) for i in range(n) for j in range(n - 1)]
    rest = np.c_[ij * 10.0, np.zeros(len(ij))]
    gm = grid_model(np.array(edges), len(rest))
    allowed = np.ones(len(gm.nodes), bool)
    V = rest * 1.3                                       # a bigger head: nothing squeezed
    assert not squeezed_chains(rest, V, gm, allowed).any()
    # rows 3-5 moved 6 mm towards row 2: the chains between rows 2 and 3 at 0.4 of their length
    V = rest.copy()
    V[ij[:, 0] >= 3, 0] -= 6.0
    sq = squeezed_chains(rest, V, gm, allowed)
    assert 0.4 < SQUEEZE_RATIO and sq.sum() == n
    ends = ij[gm.nodes[gm.adj[sq]]]
    assert set(map(tuple, np.sort(ends[:, :, 0], axis=1).tolist())) == {(2, 3)}


@pytest.fixture(scope="module")
def seed_13(tmp_path_factory):
    from headmodel.generic import load_generic_head
    from helpers.photo_truth import photo_subject

    subject, truth = photo_subject(tmp_path_factory.mktemp("seed13"), 13)
    scene, fps = load_generic_head()
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    return subject, truth, scene, fps, imgs


def _fit_13(seed_13, **changes):
    from fitting.photo.fit_photos import fit_neutral_to_photos

    subject, truth, scene, fps, imgs = seed_13
    return fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                 subject / "photos" / "cameras.json", texture=False, paths=("front.png", "side.png"),
                                 **changes)


def test_seed_13_whose_forehead_is_labelled_a_row_up_is_refused_naming_the_front_photo(seed_13, monkeypatch):
    """Seed 13 covers well (0.54 of its junctions labelled) and meets its labels (p90 0.4 px),
    but every start labels its forehead a row up (front labels 0.76 right): feature points
    4.3 mm off where right fits end 0.6-2.0 mm.  The lines above its eyes lie off the paint:
    with the patches left where the rounds put them (no moves), the fit is refused."""
    from fitting.photo import fit_steps

    monkeypatch.setattr(fit_steps, "MAX_MOVES", 0)
    with pytest.raises(InputError, match=r"^front\.png: \d+\.\d% of the fitted grid's \d+ lines next to labels lie off "
                                         r"the paint in this photo \(at most 7%\)"):
        _fit_13(seed_13)


def test_seed_13_is_fitted_right_once_its_wrong_patches_are_moved_back(seed_13):
    """The same refused labelling, its islands moved a node along the grid one after another
    while the evidence improves (fitting.photo.patch_shift; docs/photo_study.md "A patch moved
    a node along the grid"): the moves are reported, the fit is accepted with headroom, and
    its feature points lie as right fits' do (0.6-2.0 mm; 4.3 mm unmoved)."""
    from helpers.photo_truth import shape_errors

    subject, truth, *_ = seed_13
    told = []
    res = _fit_13(seed_13, progress=told.append)
    assert any("moving patches of its labels a node along the grid" in line for line in told), told
    moved = res.metrics["patch_moved"]
    assert moved["headroom_before"] < 0 <= moved["headroom"] == res.metrics["confidence"]["headroom"], moved
    e = shape_errors(res, truth, subject / "truth")
    assert e["feature_point_error_mm_median"] <= 2.0 and e["face_fit_to_truth_mm_median"] <= 0.5, e


def test_seed_14_whose_upper_lip_a_start_labelled_a_row_off_is_fitted_right(tmp_path):
    """Seed 14's grid start (before the start search, fitting.photo.pose_search) labelled its
    upper lip a row off (19-25 grid chains squeezed, feature points 3.1 mm off); its evidence
    refused that start and the next one was kept (feature points 1.6 mm).  The searched start
    labels the lip right itself (one start; feature points 1.5 mm, squeezing none); either
    way what is kept must squeeze under MAX_SQUEEZED with its feature points as right fits'
    (0.6-2.0 mm).  That a refused start makes the others run is tests/fitting/photo/
    test_starts.py's."""
    from helpers.photo_truth import fit_synthetic_photos, shape_errors

    subject, _, _, truth, _, res, acc = fit_synthetic_photos(tmp_path, 14)
    m = res.metrics
    assert m["confidence"]["squeezed"]["share"] < MAX_SQUEEZED and m["confidence"]["headroom"] > 0, m["confidence"]
    e = shape_errors(res, truth, subject / "truth")
    assert e["feature_point_error_mm_median"] <= 2.0, e
