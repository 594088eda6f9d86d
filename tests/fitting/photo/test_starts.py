"""Which start pose the photo fit keeps (fitting.photo.starts)."""

import numpy as np

from fitting.photo.starts import best_start


def _run_with(cover: dict):
    """run(M) labelling cover[M[0, 3]] of 100 front and 100 side junctions."""
    def run(M):
        n = int(round(100 * cover[float(M[0, 3])]))
        lab = np.where(np.arange(100) < n, 1, -1)
        return None, None, {"front": lab, "side": lab}, {}
    return run


def _pose(k):
    M = np.eye(4)
    M[0, 3] = k
    return M


def test_the_first_start_is_kept_when_it_covers_well_and_the_others_are_not_computed():
    asked = []

    def later(k):
        def f():
            asked.append(k)
            return _pose(k)
        return f

    sec = {}
    (M, *_), tried = best_start([_pose(0), later(1), later(2)], _run_with({0: 0.7, 1: 0.9, 2: 0.2}),
                                {"front": 100, "side": 100}, sec=sec)
    assert tried == 1 and M[0, 3] == 0 and asked == [] and "initial_pose_s" not in sec


def test_a_start_that_covers_poorly_makes_the_others_run_and_the_best_is_kept():
    sec = {"initial_pose_s": 1.0}
    covers = []
    (M, _, _, labels, _), tried = best_start([_pose(0), lambda: _pose(1), lambda: _pose(2)],
                                             _run_with({0: 0.3, 1: 0.5, 2: 0.4}), {"front": 100, "side": 100},
                                             0.55, sec=sec, covers=covers)
    assert tried == 3 and M[0, 3] == 1 and (labels["front"] >= 0).sum() == 50
    assert covers == [0.3, 0.5, 0.4]
    assert sec["initial_pose_s"] > 1.0              # the lazy starts' time is added
    # stops at the first that covers well
    _, tried = best_start([_pose(0), lambda: _pose(1), lambda: _pose(2)], _run_with({0: 0.3, 1: 0.6, 2: 0.9}),
                          {"front": 100, "side": 100}, 0.55)
    assert tried == 2
    # the default: a start is kept unless it covers clearly poorly (right fits: >= 0.51)
    _, tried = best_start([_pose(0), lambda: _pose(1)], _run_with({0: 0.5, 1: 0.9}), {"front": 100, "side": 100})
    assert tried == 1


def test_a_start_its_evidence_refuses_makes_the_others_run_and_one_it_accepts_is_kept():
    # seed 14: its first start covers well but squeezes the upper lip; the next ones do not
    refused = {0.0}
    passes = (lambda result: float(result[2]["front"][0]) not in refused)

    def run_with(cover):
        plain = _run_with(cover)

        def run(M):
            rest, V, labels, report = plain(M)
            # the start's own number in its first label, for passes to read
            return rest, V, {v: np.where(lab >= 0, M[0, 3], -1) for v, lab in labels.items()}, report
        return run

    (M, *_), tried = best_start([_pose(0), lambda: _pose(1), lambda: _pose(2)], run_with({0: 0.9, 1: 0.6, 2: 0.5}),
                                {"front": 100, "side": 100}, 0.55, passes=passes)
    assert tried == 2 and M[0, 3] == 1
    # none accepted: the one covering most is kept (and the fit's last check refuses it)
    refused |= {1.0, 2.0}
    (M, *_), tried = best_start([_pose(0), lambda: _pose(1), lambda: _pose(2)], run_with({0: 0.6, 1: 0.9, 2: 0.5}),
                                {"front": 100, "side": 100}, 0.55, passes=passes)
    assert tried == 3 and M[0, 3] == 1


def test_a_start_that_finds_nothing_is_skipped():
    # the face-feature start gives None when no face is found in the front photo
    (M, *_), tried = best_start([_pose(0), lambda: None, _pose(2)], _run_with({0: 0.2, 2: 0.6}),
                                {"front": 100, "side": 100})
    assert M[0, 3] == 2 and tried == 2
