"""What of a registration's motion its capture scan shows (adt_synthesis._scan_steps.capture_coverage),
on the generic Face with a hinge jaw and a noise-free scan of its own vertices."""

import numpy as np

from adt_synthesis._scan_steps import capture_coverage
from helpers.capture_families import OPEN_JAW_MAX, hinge_displacement, jaw_weight, random_hinge


def _hinge():
    from headmodel.generic import load_generic_head
    from headmodel.geometry import vertex_normals

    scene, fps = load_generic_head()
    V0, F = scene.world_points("Face"), scene.node("Face").triangles()
    h = random_hinge(np.random.default_rng(7), V0, fps)
    Vt = V0 + hinge_displacement(V0, jaw_weight(V0, F, fps), h, OPEN_JAW_MAX)
    return V0, F, Vt, vertex_normals(Vt, F)


def test_a_scan_that_sees_everything_leaves_nothing_unseen():
    V0, F, Vt, N = _hinge()
    c = capture_coverage(V0, Vt, F, Vt, N)
    moving = np.linalg.norm(Vt - V0, axis=1) > 0.5
    assert c["moving_vertices"] == moving.sum()
    # each vertex is its own scan point: nothing unseen, on the plane
    assert c["unseen_share"] == 0.0 and c["unseen_motion_mm"] == 0.0
    assert c["seen_plane_mm"] < 1e-9


def test_a_hole_over_the_chin_is_counted_with_its_motion():
    V0, F, Vt, N = _hinge()
    m = np.linalg.norm(Vt - V0, axis=1)
    chin = np.argmax(m)
    hole = np.linalg.norm(Vt - Vt[chin], axis=1) < 15.0     # no scan point within 15 mm of the chin
    c = capture_coverage(V0, Vt, F, Vt[~hole], N[~hole])
    moving = m > 0.5
    # the vertices more than 2 mm inside the hole are unseen: their share and mean motion
    inside = np.linalg.norm(Vt - Vt[chin], axis=1) < 13.0
    assert inside[moving].mean() > 0.02
    assert inside[moving].mean() - 1e-9 <= c["unseen_share"] <= hole[moving].mean() + 1e-9
    assert c["unseen_motion_mm"] > np.median(m[moving])        # the chin moves furthest
    # a scan's edge points match nothing either
    assert capture_coverage(V0, Vt, F, Vt, N, np.ones(len(Vt), bool))["unseen_share"] == 1.0


def test_a_capture_without_motion_reports_no_moving_skin():
    V0, F, _, _ = _hinge()
    from headmodel.geometry import vertex_normals

    c = capture_coverage(V0, V0, F, V0, vertex_normals(V0, F))
    assert c["moving_vertices"] == 0 and c["unseen_share"] is None
