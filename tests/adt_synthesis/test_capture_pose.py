"""The rigid pose of a capture: from the session's pose, and from the profile features only
when the session's pose leaves the face off the scan (the profile search costs 0.6-1.0 s a
capture and, where the session's pose already holds the face, came to the same pose:
docs/capture_registration.md, "Time per capture")."""

from __future__ import annotations

import numpy as np
import pytest

import adt_synthesis.capture_pose as capture_pose
from fitting.rigid import invert
from fitting.scan.cleaning import clean_scan, working_cloud
from headmodel.generic import generic_regions
from helpers.capture_families import hinge_case


@pytest.fixture(scope="module")
def capture():
    case = hinge_case(1, (360.0,), n_points=40_000)
    work = working_cloud(clean_scan(case.captures[0].scan, outliers_and_normals=False), 1.5)
    return case, work


def _pose(case, work, guess, monkeypatch):
    calls = []
    real = capture_pose.profile_pose

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)
    monkeypatch.setattr(capture_pose, "profile_pose", counted)
    regions = generic_regions()
    V0, F = case.scene.world_points("Face"), case.scene.node("Face").triangles()
    M, rmse = capture_pose.still_region_pose(V0, F, regions["rigid"], work, guess, case.scene, case.feature_points,
                                             regions["face"])
    return M, rmse, len(calls)


def test_the_session_pose_that_holds_the_face_is_not_searched_again(capture, monkeypatch):
    case, work = capture
    M, rmse, calls = _pose(case, work, invert(case.scan_to_model), monkeypatch)
    assert calls == 0 and rmse < 1.5


def test_a_session_pose_far_off_is_searched_from_the_profile(capture, monkeypatch):
    case, work = capture
    off = np.eye(4)
    off[:3, 3] = [0.0, 0.0, 70.0]          # the session's pose 70 mm off, as synth seed 3's was
    right, _, _ = _pose(case, work, invert(case.scan_to_model), monkeypatch)
    M, _, calls = _pose(case, work, off @ invert(case.scan_to_model), monkeypatch)
    V = case.scene.world_points("Face")[generic_regions()["face"]]
    moved = np.linalg.norm((V @ M[:3, :3].T + M[:3, 3]) - (V @ right[:3, :3].T + right[:3, 3]), axis=1)
    assert calls == 1 and np.median(moved) < 0.5
