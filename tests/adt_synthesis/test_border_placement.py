"""Borders between the captures: captures still reproduced, curved motion followed better."""

from __future__ import annotations

import numpy as np
import pytest

from adt_synthesis.border_placement import curved_side_borders
from adt_synthesis.intervals import best_piecewise_error, choose_borders, evaluate_piecewise, fit_displacements

CURVES = {"quadratic": lambda F: (F / 1000) ** 2, "arc": lambda F: 1 - np.cos(1.2 * F / 1000),
          "cubic": lambda F: (F / 1000) ** 3, "saturating": lambda F: 1 - np.exp(-2 * F / 1000)}


def _motion(F, curve):
    """(n, 2, 3): one vertex following the curve, one moving linearly."""
    F = np.asarray(F, dtype=np.float64)
    return np.stack([np.stack([np.c_[curve(F), 0.3 * curve(F), 0 * F][i], [F[i] / 1000, 0, 0]]) for i in range(len(F))])


def _between_error(F_caps, borders, curve):
    dense = np.linspace(10, F_caps[-1], 100)
    D = fit_displacements(F_caps, _motion(F_caps, curve), borders, 1.0)
    err = np.linalg.norm(evaluate_piecewise(dense, borders, D, 1.0) - _motion(dense, curve), axis=2).mean()
    best = best_piecewise_error(dense, _motion(dense, curve), borders, 1.0).mean()
    at_caps = np.abs(evaluate_piecewise(F_caps, borders, D, 1.0) - _motion(F_caps, curve)).max()
    return err, best, at_caps


@pytest.mark.parametrize("curve", list(CURVES))
@pytest.mark.parametrize("caps", [[333, 667, 1000], [200, 500, 1000], [100, 400, 1000], [500, 1000]])
def test_curved_borders_keep_captures_and_beat_borders_at_captures(curve, caps):
    caps = np.array(caps, dtype=np.float64)
    curved = choose_borders(caps, bidirectional=False, motion=_motion(caps, CURVES[curve]))
    at = choose_borders(caps, bidirectional=False, placement="captures")
    e_curved, best_curved, miss = _between_error(caps, curved, CURVES[curve])
    e_at, best_at, _ = _between_error(caps, at, CURVES[curve])
    assert miss < 1e-9                                  # the captures are still reproduced exactly
    assert e_curved <= 1.001 * e_at                     # never worse between the captures
    if len(caps) == 3:                                  # three captures show the curve: clearly better
        assert e_curved < 0.8 * e_at
    # the chord polygon is 1.5-2.4x the best answer for its borders; the placed borders are near theirs
    assert e_at > 1.5 * best_at and e_curved < 1.4 * best_curved


def test_quadratic_model_without_the_motion():
    caps = np.array([333.0, 667.0, 1000.0])
    b = choose_borders(caps, bidirectional=False)
    e_curved, best, _ = _between_error(caps, b, CURVES["quadratic"])
    e_at, _, _ = _between_error(caps, choose_borders(caps, bidirectional=False, placement="captures"),
                                CURVES["quadratic"])
    assert b[-1] == 1000 and e_curved < 0.7 * e_at and e_curved < 1.1 * best


def test_one_capture_close_captures_and_signs():
    assert curved_side_borders([400]).tolist() == [400]
    assert curved_side_borders([-300]).tolist() == [-300]
    neg = curved_side_borders([-1000, -500, -333])
    assert neg[-1] == -1000 and np.all(np.diff(np.abs(neg)) > 0) and np.all(neg < 0)
    assert curved_side_borders([1, 2, 3]).tolist() == [1, 2, 3]      # no room between them
    b = choose_borders([-600, -300, 200, 400, 600], bidirectional=True)
    assert b.tolist().count(0) == 1 and b[0] == -600 and b[-1] == 600 and np.all(np.diff(b) > 0)


def test_placement_is_checked():
    with pytest.raises(ValueError, match="placement"):
        choose_borders([100], bidirectional=True, placement="middle")
