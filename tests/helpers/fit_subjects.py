"""Synthetic subjects for the fit_scan tests: the generic head, smoothly deformed, scanned.

Not a test module (leading underscore): shared by test_fitting_fit_scan*.py.
"""

import sys
from functools import lru_cache
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from _synthetic_scan import range_scan, smooth_deformation  # noqa: E402


@lru_cache(maxsize=1)
def generic():
    """(Scene, feature points, regions) of the project's generic head (do not mutate)."""
    from headmodel.generic import generic_regions, load_generic_head

    scene, fps = load_generic_head()
    return scene, fps, generic_regions()


def subject(n_points=80_000, deform_seed=2, scan_seed=3, **scan_kw):
    """(V0 generic Face (n, 3), Vt true Face (n, 3), F, points, pose model->scan, colours).

    The tests use the default seeds; bench/threshold_spread.py draws other subjects and scans
    with the same recipe to measure the spread their bounds are set from."""
    scene, _, _ = generic()
    V0 = scene.world_points("Face")
    F = scene.node("Face").triangles()
    Vt = smooth_deformation(V0, seed=deform_seed, amplitude_mm=3.0)
    P, N, pose, C = range_scan(Vt, F, n_points=n_points, seed=scan_seed, with_colors=True, **scan_kw)
    return V0, Vt, F, P, pose, C


def cheek(Vt):
    """A point on the left cheek of the true face (3,)."""
    return Vt[np.argmin(np.linalg.norm(Vt - (Vt.mean(axis=0) + [45.0, 0.0, 60.0]), axis=1))]


def truth_in_model(res, pose, Vt, unit_mm=1.0):
    """The true Face in the fit's model coordinates (through the fit's own scan_to_model)."""
    from fitting.rigid import transform_points

    return transform_points(res.scan_to_model @ np.diag([1 / unit_mm] * 3 + [1.0]) @ pose, Vt)
