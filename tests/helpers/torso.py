"""A torso under a capture scan's head: scan of what the model does not have (issue 17).

Shared by tests/adt_synthesis/test_capture_scan_beyond_model.py and
bench/capture_torso_study.py.
"""

from __future__ import annotations

import numpy as np

from fitting.rigid import transform_normals, transform_points
from fitting.scan.cleaning import ScanCloud

__all__ = ["torso_points", "with_torso"]


def torso_points(case, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) points and normals on the front of an elliptic torso 30-330 mm under the Face's
    lowest vertex of a helpers.capture_families.CaptureCase, in the model's (world) frame:
    nothing of the model is there."""
    W = case.scene.world_points("Face")
    centre = W.mean(axis=0)
    a = rng.uniform(-0.45 * np.pi, 0.45 * np.pi, n)
    y = W[:, 1].min() - rng.uniform(30.0, 330.0, n)
    P = np.c_[centre[0] + 170.0 * np.sin(a), y, centre[2] - 40.0 + 110.0 * np.cos(a)]
    N = np.c_[np.sin(a) / 170.0, np.zeros(n), np.cos(a) / 110.0]
    return P, N / np.linalg.norm(N, axis=1, keepdims=True)


def with_torso(case, scan, *, times: float = 6.0, seed: int = 5):
    """The capture ScanCloud ``scan`` of ``case`` with ``times`` as many torso points added,
    in the scan's frame (the neutral scan's pose stands for the capture's: the torso need
    not be exact, only far from the head)."""
    Pt, Nt = torso_points(case, int(times * len(scan.points)), np.random.default_rng(seed))
    to_scan = np.linalg.inv(case.scan_to_model)
    return ScanCloud(np.vstack([scan.points, transform_points(to_scan, Pt)]),
                     np.vstack([scan.normals, transform_normals(to_scan, Nt)]))
