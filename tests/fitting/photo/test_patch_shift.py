"""A patch of grid labels moved one node along each grid direction, on a plain quad grid: one
of the moves puts a patch labelled a row off back, every move is a translation along the
grid, and the search keeps only a move its judge accepts without losing labels."""

import numpy as np

from fitting.photo.grid_label import neighbours
from fitting.photo.patch_shift import best_translation, patch_islands, translated

N = 7


def _edges(n=N):
    e = [(r * n + c, r * n + c + 1) for r in range(n) for c in range(n - 1)]
    e += [(r * n + c, (r + 1) * n + c) for r in range(n - 1) for c in range(n)]
    return np.array(e)


def _row_off():
    """(truth, labels): rows 4-5 of columns 1-4 labelled as rows 3-4 (a forehead a row up),
    with the row between them and the rest (row 3) left unlabelled, as a fit whose shape
    took the wrong patch leaves it: no photo edge joins the patch to the rest with grid
    neighbours, so it is an island of its own."""
    truth = np.arange(N * N)
    lab = truth.copy()
    for r in (4, 5):
        for c in range(1, 5):
            lab[r * N + c] = (r - 1) * N + c
    lab[[3 * N + c for c in range(1, 5)]] = -1
    return truth, lab


def test_one_move_puts_a_patch_a_row_off_back():
    mn = neighbours(_edges(), N * N)
    truth, lab = _row_off()
    patch = [r * N + c for r in (4, 5) for c in range(1, 5)]
    isl = patch_islands(lab, mn, mn, min_size=4)
    assert sorted(isl[0].tolist()) == patch          # the patch, after the largest (the rest)
    moves = translated(isl[0], lab, mn, mn, np.ones(N * N, bool))
    assert any((m[patch] == truth[patch]).all() for m in moves)
    for m in moves:
        # a translation: every moved member one grid edge from its old node, all distinct
        moved = [j for j in patch if m[j] >= 0]
        assert all(m[j] in mn[lab[j]] for j in moved)
        assert len(set(m[moved].tolist())) == len(moved)
        # nothing outside the patch changes
        outside = np.setdiff1d(np.arange(N * N), patch)
        assert (m[outside] == lab[outside]).all()


def test_a_move_along_a_line_carries_every_node_one_along_it():
    mn = neighbours(_edges(), N * N)
    lab = np.full(N * N, -1)
    line = [3 * N + c for c in range(1, 5)]
    lab[line] = line
    moves = translated(np.array(line), lab, mn, mn, np.ones(N * N, bool))
    along = [m for m in moves if m[line[0]] == line[0] + 1]
    assert len(along) == 1 and along[0][line].tolist() == [j + 1 for j in line]


def test_a_move_onto_nodes_not_allowed_or_taken_is_not_offered():
    mn = neighbours(_edges(), N * N)
    truth, lab = _row_off()
    patch = np.array([r * N + c for r in (4, 5) for c in range(1, 5)])
    allowed = np.ones(N * N, bool)
    allowed[[4 * N + c for c in range(1, 5)]] = False      # the true row 4 unseen
    back = [m for m in translated(patch, lab, mn, mn, allowed) if (m[patch] == truth[patch]).all()]
    assert not back


def test_the_search_keeps_the_judged_best_and_never_a_move_losing_labels():
    edges = _edges()
    mn = neighbours(edges, N * N)
    truth, lab = _row_off()
    allowed = np.ones(N * N, bool)

    def judge(trial):
        lab_v = trial["front"]
        right = int(((lab_v == truth) & (lab_v >= 0)).sum())
        # accepted only when at most one labelled junction is wrong
        wrong = int(((lab_v != truth) & (lab_v >= 0)).sum())
        return 1.0 - wrong, int((lab_v >= 0).sum()), right

    found = best_translation({"front": lab}, {"front": edges}, edges, allowed, judge)
    assert found is not None
    room, right, info = found
    assert room == 1.0 and right == int((lab >= 0).sum()) and info == {"view": "front", "junctions": 8}

    def losing(trial):
        room, labelled, right = judge(trial)
        return room, labelled - 1, right

    assert best_translation({"front": lab}, {"front": edges}, edges, allowed, losing) is None
    assert best_translation({"front": lab}, {"front": edges}, edges, allowed,
                            lambda t: (-0.5, 99, None)) is None
