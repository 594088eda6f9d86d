"""fitting.scan.clutter: a floor, a wall and floaters found in any unit and frame; the head kept."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fitting.scan.clutter import clutter_mask
from fitting.scan.profile_points import surface_samples
from headmodel.generic import load_generic_head


def _head_points(n=40000, seed=0) -> np.ndarray:
    """n points on the generic head's skin and hair (mm), as a scanner samples a surface."""
    scene, _ = load_generic_head()
    parts = [surface_samples(scene.world_points(name), scene.node(name).triangles(), n // 2, seed)[0]
             for name in ("Face", "Hair")]
    return np.vstack(parts)


def _with_clutter(H, rng, *, wall=False):
    """H plus a floor disc 30 mm under it (r 300 mm), optionally a wall 200 mm behind, and
    40 floaters up to 400 mm away; returns the points and the (N,) truth of which are H."""
    lo, c = H.min(axis=0), H.mean(axis=0)
    m = 6000
    r, a = 300.0 * np.sqrt(rng.random(m)), rng.uniform(0, 2 * np.pi, m)
    parts = [H, np.c_[c[0] + r * np.cos(a), np.full(m, lo[1] - 30.0), c[2] + r * np.sin(a)]]
    if wall:
        parts.append(np.c_[rng.uniform(-300, 300, m) + c[0], rng.uniform(-300, 300, m) + c[1],
                           np.full(m, H[:, 2].min() - 200.0)])
    parts.append(c + rng.uniform(-400, 400, (40, 3)))
    P = np.vstack(parts)
    return P, np.arange(len(P)) < len(H)


@pytest.mark.parametrize("seed, unit_mm, wall", [(0, 1.0, False), (1, 1000.0, True), (2, 25.4, False),
                                                 (3, 10.0, True)])
def test_floor_wall_and_floaters_go_and_the_head_stays_in_any_unit_and_frame(seed, unit_mm, wall):
    rng = np.random.default_rng(seed)
    P, head = _with_clutter(_head_points(seed=seed), rng, wall=wall)
    R = Rotation.random(random_state=seed).as_matrix()
    keep = clutter_mask((P @ R.T + rng.uniform(-300, 300, 3)) / unit_mm)
    assert keep[head].mean() > 0.97               # the head, hair and neck are the subject
    assert keep[~head].mean() < 0.05              # nearly all of the floor, wall and floaters go


def test_a_head_alone_is_kept_whole():
    H = _head_points(seed=4)
    assert clutter_mask(H / 1000.0).mean() > 0.99


def test_few_points_are_kept_and_bad_shapes_refused():
    assert clutter_mask(np.zeros((50, 3))).all()
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        clutter_mask(np.zeros((500, 2)))
