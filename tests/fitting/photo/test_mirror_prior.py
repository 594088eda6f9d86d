"""The far half's depth from the near half's mirror image (fitting.photo.symmetry)."""

import numpy as np

from fitting.photo.symmetry import mirror_nodes, mirror_targets, symmetry_plane


def _rotation(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def test_twins_are_found_by_reflection_and_centre_nodes_are_their_own():
    V = np.array([[10.0, 0, 5], [-10.0, 0, 5], [0.0, 20, 9], [30.0, 1, 0], [-33.0, 1, 0]])
    twin = mirror_nodes(V, np.arange(5))
    assert twin.tolist() == [1, 0, 2, -1, -1]
    assert mirror_nodes(V, np.array([0, 2]), tol_mm=0.5).tolist() == [-1, 1]


def _face(R, t):
    """A symmetric point face (local x = 0 its plane) turned by R and moved by t: near-half
    points, their twins on the far half, centre-line points, and rays from a camera in front."""
    rng = np.random.default_rng(3)
    near = np.c_[rng.uniform(15, 60, 30), rng.uniform(-60, 60, 30), rng.uniform(-30, 30, 30)]
    mid = np.c_[np.zeros(8), rng.uniform(-60, 60, 8), rng.uniform(-10, 35, 8)]
    far = near * [-1.0, 1.0, 1.0]
    cam = np.array([0.0, 0.0, 900.0])
    P = lambda X: X @ R.T + t  # noqa: E731
    rays = P(far) - cam
    return P(near), P(far), rays / np.linalg.norm(rays, axis=1, keepdims=True), P(mid)


def test_the_plane_is_found_from_where_the_reflections_meet_the_far_rays():
    """Turned 12 deg with a start guess 4 deg off: the plane comes back to 1e-6; from fewer
    than 6 pairs, none."""
    R, t = _rotation(12.0), np.array([4.0, -2.0, 7.0])
    near, far, rays, mid = _face(R, t)
    far_on_ray = far + 40.0 * rays            # the far points' depth unknown: anywhere on the ray
    n, off = symmetry_plane(near, far_on_ray, rays, mid, _rotation(16.0)[:, 0])
    assert np.allclose(n, R[:, 0], atol=1e-6) and abs(off - R[:, 0] @ t) < 1e-5
    assert symmetry_plane(near[:5], far[:5], rays[:5], mid, R[:, 0]) is None


def test_a_single_view_node_is_given_its_twins_reflected_depth_on_its_own_ray():
    """The far nodes' current targets 6 mm too deep along their rays: the targets returned
    sit on the rays at the twins' reflections; a pair labelled a row apart (its reflection
    12 mm off the ray) and a node whose twin is seen by one photo too give none."""
    R, t = _rotation(12.0), np.array([4.0, -2.0, 7.0])
    near, far, rays, mid = _face(R, t)
    k = len(near)
    tgt = np.vstack([near, far + 6.0 * rays, mid])
    ray = np.vstack([np.zeros_like(near), rays, np.zeros_like(mid)])
    ray[2 * k:] = (mid - [0.0, 0.0, 900.0]) / np.linalg.norm(mid - [0.0, 0.0, 900.0], axis=1, keepdims=True)
    twin = np.r_[np.arange(k, 2 * k), np.arange(k), np.arange(2 * k, 2 * k + len(mid))]
    tgt[k + 1] += np.cross(rays[1], [0.0, 1.0, 0.0]) / np.linalg.norm(np.cross(rays[1], [0.0, 1.0, 0.0])) * 12.0
    ray[2] = rays[2]                           # node 2 seen by one photo: its twin gets nothing
    idx = np.arange(len(tgt))
    nodes, x = mirror_targets(idx, tgt, ray, twin, _rotation(15.0)[:, 0])
    got = dict(zip(nodes.tolist(), x))
    assert set(got) == set(range(k, 2 * k)) - {k + 1, k + 2}
    for j in got:
        # the mislabelled pair, weighed down (soft L1) but not out, moves the reflections by up to ~0.06 mm here
        assert np.allclose(got[j], far[j - k], atol=0.1), j
