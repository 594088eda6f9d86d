"""The start pose's search on a two-sided chamfer (fitting.photo.pose_search) and the paint's
robust moments (fitting.photo.projection.moments), on a synthetic person's photos."""

import numpy as np
import pytest

from fitting.photo.pose_search import paint_points, search_start, two_sided_cost
from fitting.photo.projection import moments


def test_moments_ignore_paint_found_off_the_head():
    rng = np.random.default_rng(0)
    head = rng.normal(0, 60, (4000, 2)) + (500, 400)
    shirt = rng.normal(0, 15, (400, 2)) + (150, 1100)          # 10 % of the paint, far below
    c0, r0 = moments(head)
    c1, r1 = moments(np.vstack([head, shirt]))
    all_paint = np.vstack([head, shirt])
    mean_shift = np.linalg.norm(all_paint.mean(axis=0) - head.mean(axis=0))
    assert np.linalg.norm(c1 - c0) < 0.2 * r0 and np.linalg.norm(c1 - c0) < 0.2 * mean_shift
    assert abs(r1 / r0 - 1) < 0.15


@pytest.fixture(scope="module")
def placed(tmp_path_factory):
    """(head placement, distance images, paint points, the truth's pose) of synthetic person 3."""
    from fitting.neutral_fit import working_skin
    from fitting.rigid import umeyama
    from fitting.photo.fit_steps import read_photos
    from fitting.photo.pose import head_mesh
    from fitting.photo.pose_steps import head_placement, paint_distances
    from headmodel.generic import load_generic_head
    from headmodel.geometry import vertex_normals
    from headmodel.grid import generic_grid
    from helpers.photo_truth import photo_subject
    import imageio.v3 as iio

    subject, truth = photo_subject(tmp_path_factory.mktemp("search"), 3)
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    _, cams, dets, _ = read_photos(imgs, truth["board"], subject / "photos" / "cameras.json", None, {})
    scene, fps = load_generic_head()
    scene, ifs, _, V0, F = working_skin(scene, "Face")
    head = head_placement(cams, V0, vertex_normals(V0, F), generic_grid(ifs, fps), head_mesh(scene), None)
    sk = {v: d.skel for v, d in dets.items()}
    # the truth's pose: the similarity from the generic Face onto the true one (board frame)
    Wb = np.linalg.inv(truth["board_to_world"])
    Y = truth["scene"].world_points("Face") @ Wb[:3, :3].T + Wb[:3, 3]
    return head, paint_distances(sk), paint_points(sk), umeyama(V0, Y), fps["9.3"].vertex


def _truth(head, M):
    """The truth's similarity M (4, 4) as the search's (s, Rm, T)."""
    s = np.cbrt(np.linalg.det(M[:3, :3]))
    return s, (M[:3, :3] / s) @ head.R0.T, M[:3, 3] + M[:3, :3] @ head.c0


def _nose_off(head, pose, M, nose):
    P = head.pose(*pose)
    return float(np.linalg.norm(P[:3, :3] @ head.V[nose] + P[:3, 3] - (M[:3, :3] @ head.V[nose] + M[:3, 3])))


@pytest.mark.parametrize("shift", [(25.0, 0.0, 0.0), (0.0, -20.0, 15.0), (-15.0, 10.0, -25.0)])
def test_search_brings_a_start_far_off_back_to_the_person(placed, shift):
    """A start 25-30 mm off (what occluded paint did to the moments on issue 18's second
    renderer) is searched back to within 4 mm at the nose tip, and its cost falls."""
    from scipy.spatial.transform import Rotation

    head, dts, paint, M, nose = placed
    s, Rm, T = _truth(head, M)
    assert _nose_off(head, (s, Rm, T), M, nose) < 1e-6
    off = (Rm @ head.R0) @ np.asarray(shift)
    turn = Rotation.from_rotvec(np.radians(5.0) * (Rm @ head.R0)[:, 0]).as_matrix()
    start = (s * 1.04, turn @ Rm, T + off)
    info = {}
    found = search_start(head, dts, paint, start, info)
    assert _nose_off(head, start, M, nose) > 20.0
    assert _nose_off(head, found, M, nose) < 4.0
    assert info["search_cost"] < info["search_cost_start"]


def test_two_sided_cost_is_lowest_at_the_person(placed):
    head, dts, paint, M, nose = placed
    X = head.place(head.samples, 1.0, np.eye(3), np.zeros(3))
    vis = {v: np.ones(len(X), bool) for v in head.cams}
    s, Rm, T = _truth(head, M)
    c0 = two_sided_cost(head, dts, paint, vis, s, Rm, T)
    for d in np.eye(3) * 10.0:
        assert two_sided_cost(head, dts, paint, vis, s, Rm, T + d) > c0
        assert two_sided_cost(head, dts, paint, vis, s, Rm, T - d) > c0
