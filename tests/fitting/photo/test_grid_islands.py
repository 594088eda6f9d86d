"""Islands of grid labels on a plain quad grid: a patch a row off is moved back, lone labels
are dropped, and a consistent labelling or a patch sharing no photo neighbour with the rest
is left alone."""

import numpy as np

from fitting.photo.grid_islands import drop_lone, shift_islands
from fitting.photo.grid_label import neighbours

N = 6


def _grid(n=N):
    """Neighbour sets of an n x n quad grid (node r * n + c), used as both the grid and the
    photo's junction graph (junction j is node j)."""
    e = [(r * n + c, r * n + c + 1) for r in range(n) for c in range(n - 1)]
    e += [(r * n + c, (r + 1) * n + c) for r in range(n - 1) for c in range(n)]
    return neighbours(np.array(e), n * n)


def test_a_patch_labelled_a_row_off_is_moved_back():
    mn = _grid()
    truth = np.arange(N * N)
    lab = truth.copy()
    # rows 3-4 of columns 1-3 take the next row's labels (a long chin under a model placed
    # high); their row 5 junctions, whose labels they took, are unlabelled
    for r in (3, 4):
        for c in (1, 2, 3):
            lab[r * N + c] = (r + 1) * N + c
    lab[[5 * N + 1, 5 * N + 2, 5 * N + 3]] = -1
    out = shift_islands(lab, mn, mn, np.ones(N * N, bool))
    assert (out == np.where(lab >= 0, truth, -1)).all()
    # not when the nodes it would move to may not be labelled (not seen)
    allowed = np.ones(N * N, bool)
    allowed[3 * N + 2] = False
    assert (shift_islands(lab, mn, mn, allowed) == lab).all()


def test_a_consistent_labelling_and_a_patch_with_no_common_neighbour_stay():
    mn = _grid()
    lab = np.arange(N * N)
    assert (shift_islands(lab, mn, mn, np.ones(N * N, bool)) == lab).all()
    # a patch three rows off: no node is a grid neighbour of both labels across its edges
    bad = lab.copy()
    bad[[N + 2, N + 3]] = [4 * N + 2, 4 * N + 3]
    bad[[4 * N + 2, 4 * N + 3]] = -1
    assert (shift_islands(bad, mn, mn, np.ones(N * N, bool)) == bad).all()


def test_lone_labels_are_dropped_and_confirmed_ones_kept():
    mn = _grid()
    lab = np.full(N * N, -1)
    lab[[0, 1, 2]] = [0, 1, 2]              # a line of three: confirmed by each other
    lab[20] = 20                            # alone
    lab[27] = 9                             # its neighbours carry no grid neighbour of 9
    lab[28] = 28
    out = drop_lone(lab, mn, mn)
    assert out[[0, 1, 2]].tolist() == [0, 1, 2]
    assert out[20] == -1 and out[27] == -1 and out[28] == -1
