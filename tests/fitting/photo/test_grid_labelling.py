"""Grid junctions (sub-pixel), the junction graph and labelling, on rendered grids."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fitting.photo.grid_detect import detect_grid, paint_mask
from fitting.photo.grid_label import label_view, local_spacing
from fitting.photo.pose import grid_model
from helpers.painted_lines import PAINT, SKIN, paint_lines


def _warp(u, v):
    """A smooth non-affine map of grid coordinates to pixels."""
    return np.stack([40 + 28 * u + 7 * np.sin(v / 3.0) + 0.25 * u * v, 40 + 28 * v + 5 * np.sin(u / 2.5)], -1)


@pytest.fixture(scope="module")
def warped():
    t = np.linspace(0, 12, 500)
    lines = [_warp(np.full_like(t, k), t) for k in range(13)] + [_warp(t, np.full_like(t, k)) for k in range(13)]
    img = paint_lines(lines, (480, 480))
    uu, vv = np.meshgrid(np.arange(13.0), np.arange(13.0))
    return img, _warp(uu.ravel(), vv.ravel()).reshape(13, 13, 2)


def test_paint_mask_takes_lines_not_grey_black_or_white():
    img = np.zeros((60, 90, 3), np.uint8)
    img[:] = SKIN
    img[:, 20:23] = PAINT                               # a painted line
    img[:, 23] = 0.35 * SKIN + 0.65 * PAINT              # its anti-aliased border
    img[10:30, 40:60] = (128, 128, 128)                 # grey wall
    img[35:55, 40:60] = (8, 8, 14)                      # a black board square, bluish noise
    img[10:30, 65:85] = (235, 235, 240)                 # the white of an eye
    m = paint_mask(img)
    assert m[:, 20:23].all() and m[:, 23].mean() > 0.9
    assert not m[:, 30:].any() and not m[:, :18].any()


def test_junctions_are_found_at_sub_pixel_accuracy(warped):
    img, truth = warped
    det = detect_grid(img)
    crossings = truth[1:-1, 1:-1].reshape(-1, 2)          # X crossings; borders are T's and L's
    d, _ = cKDTree(det.points).query(crossings)
    assert (d < 1.5).mean() >= 0.98
    assert np.median(d) <= 0.35
    assert np.percentile(d[d < 1.5], 95) <= 0.9
    # no junction far from every grid crossing
    dj, _ = cKDTree(truth.reshape(-1, 2)).query(det.points)
    assert (dj > 2.0).sum() <= 2


def test_junction_graph_links_grid_neighbours(warped):
    img, truth = warped
    det = detect_grid(img)
    flat = truth.reshape(-1, 2)
    d, idx = cKDTree(flat).query(det.points)
    ij = np.stack(np.unravel_index(idx, (13, 13)), 1)
    e = det.edges[(d[det.edges] < 1.5).all(axis=1)]
    step = np.abs(ij[e[:, 0]] - ij[e[:, 1]]).sum(axis=1)
    assert (step == 1).mean() >= 0.97                      # edges join grid neighbours
    inner = ((ij > 0) & (ij < 12)).all(axis=1)
    deg = np.bincount(det.edges.ravel(), minlength=len(det.points))
    assert np.median(deg[inner & (d < 1.5)]) == 4


def _sphere_grid(n_lat=25, n_lon=48, r=80.0):
    """Quad lat-long sphere patch: vertices (n_lat * n_lon, 3), the grid edges, the node grid."""
    lat = np.radians(np.linspace(-60, 60, n_lat))
    lon = np.radians(np.linspace(-180, 180, n_lon, endpoint=False))
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    V = r * np.stack([np.cos(la) * np.sin(lo), np.sin(la), np.cos(la) * np.cos(lo)], -1).reshape(-1, 3)
    idx = np.arange(n_lat * n_lon).reshape(n_lat, n_lon)
    e = np.concatenate([np.stack([idx[:, :], np.roll(idx, -1, axis=1)], -1).reshape(-1, 2),
                        np.stack([idx[:-1], idx[1:]], -1).reshape(-1, 2)])
    return V, np.sort(e, axis=1), idx


def test_labels_on_a_sphere_from_a_wrong_size_estimate():
    from headmodel.camera import Camera

    V, edges, idx = _sphere_grid()
    cam = Camera.look_at([0, 0, 600.0], [0, 0, 0], size=(700, 700), fov_y_deg=22.0)
    gm = grid_model(edges, len(V))
    assert len(gm.nodes) == len(V)                      # every lat-long vertex is a crossing
    facing = V[gm.nodes, 2] / 80.0 > 0.35
    uv, _ = cam.project(V)
    # painted lines: the edges' visible polylines, densely sampled on the sphere
    t = np.linspace(0, 1, 12)[:, None]
    lines = []
    for a, b in edges:
        if V[a, 2] > 10 and V[b, 2] > 10:
            P = V[a] + t * (V[b] - V[a])
            P = 80.0 * P / np.linalg.norm(P, axis=1, keepdims=True)
            lines.append(cam.project(P)[0])
    img = paint_lines(lines, (700, 700), width=2.2)
    det = detect_grid(img)
    # the estimate: 2.5 % too big, shifted and turned a little: about 9 px (0.6 node
    # spacings) off, as the initial pose of a photo fit can be
    from headmodel.geometry import axis_angle_matrix

    Ve = 1.025 * V @ axis_angle_matrix([0.2, 1.0, 0.1], np.radians(1.0)).T + [1.0, -1.0, 0.0]
    pred, _ = cam.project(Ve[gm.nodes])
    assert np.median(np.linalg.norm(pred[facing] - uv[gm.nodes][facing], axis=1)) > 7.0
    labels, _ = label_view(det.points, det.edges, pred, facing, gm.adj, pred_near=V[gm.nodes, 2] > 4.0)
    truth = uv[gm.nodes]
    vis = np.flatnonzero(facing)
    sp = local_spacing(truth[vis])
    L = np.flatnonzero(labels >= 0)
    _, k = cKDTree(truth[vis]).query(det.points[L])
    correct = vis[k] == labels[L]
    assert correct.mean() >= 0.98
    resolvable = vis[sp >= 8.0]
    assert np.isin(resolvable, labels[L][correct]).mean() >= 0.75


def test_the_fit_knows_the_grid_the_photos_are_painted_with():
    """headmodel.grid (what fitting may import) and synth.grid (what paints the
    synthetic photos) must give the same grid on the generic head."""
    from headmodel.generic import load_generic_head
    from headmodel.grid import generic_grid
    from synth.grid import grid_edges

    scene, fps = load_generic_head()
    face = scene.node("Face")
    ours = generic_grid(face, fps)
    theirs = grid_edges(face.face_sizes, face.face_index, seed_vertex=fps["9.3"].vertex)
    assert ours.shape == theirs.shape and (ours == theirs).all()
    gm = grid_model(ours, len(face.points))
    assert len(gm.nodes) > 500 and len(gm.adj) > len(gm.nodes)


def test_a_patch_the_prediction_puts_a_column_off_is_relabelled(warped):
    """The estimate is right on the left and drifts to 0.9 node spacings (-24 px) off on
    the right: nodes there pair with the junction one column to the left, a patch that
    agrees with itself.  The second pass warps the prediction through the labels the graph
    confirms (the left part) and labels again."""
    img, truth = warped
    det = detect_grid(img)
    idx = np.arange(169).reshape(13, 13)
    adj = np.concatenate([np.stack([idx[:, :-1], idx[:, 1:]], -1).reshape(-1, 2),
                          np.stack([idx[:-1], idx[1:]], -1).reshape(-1, 2)])
    flat = truth.reshape(-1, 2)
    u = np.tile(np.arange(13.0), 13)
    pred = flat + np.stack([-24.0 * np.clip((u - 6) / 6, 0, 1), 0 * u], -1)
    ok = np.ones(169, bool)
    _, right = cKDTree(flat).query(det.points)
    wrong = {}
    for relabel in (False, True):
        labels, _ = label_view(det.points, det.edges, pred, ok, adj, warp=False, relabel=relabel)
        L = labels >= 0
        wrong[relabel] = int((labels[L] != right[L]).sum())
        if relabel:
            assert L.sum() >= 160 and wrong[relabel] == 0, wrong
    assert wrong[False] >= 10, wrong                     # the case is one the first pass gets wrong


def test_islands_contradicting_the_main_grid_are_not_trusted():
    from fitting.photo.grid_islands import drop_islands, trusted_junctions
    from fitting.photo.grid_label import neighbours

    # a path of 10 junctions along one grid line of nodes 0..11; junctions 6-8 labelled
    # one node along (7-9): a patch that agrees with itself
    jedges = np.stack([np.arange(9), np.arange(1, 10)], 1)
    adj = np.stack([np.arange(11), np.arange(1, 12)], 1)
    labels = np.array([0, 1, 2, 3, 4, -1, 7, 8, 9, -1])
    jn, mn = neighbours(jedges, 10), neighbours(adj, 12)
    # junction 4 (label 4) is two photo edges from junction 6 (label 7): three grid edges
    assert trusted_junctions(labels, jn, mn, min_size=2).tolist() == [True] * 5 + [False] * 5
    assert (drop_islands(labels, jn, mn, min_size=4) == [0, 1, 2, 3, 4, -1, -1, -1, -1, -1]).all()
    assert (drop_islands(labels, jn, mn, min_size=3) == labels).all()      # as big as that: kept
    ok = labels.copy()
    ok[6:9] = [6, 7, 8]
    assert trusted_junctions(ok, jn, mn, min_size=2)[ok >= 0].all()


def test_a_seed_must_be_clearly_nearer_its_node_than_a_node_seen_at_a_grazing_angle():
    """Perfectly detected 13 x 13 grid, prediction exact but for node 84 (3 px off); a node
    seen at a grazing angle (169: no seed, no growth, but its paint may show) is predicted
    5 px from node 84's junction.  That junction, cut off from its photo neighbours so only
    a seed could label it, is about as near to either: left unlabelled."""
    uu, vv = np.meshgrid(np.arange(13.0), np.arange(13.0))
    flat = 40 + 28 * np.stack([uu.ravel(), vv.ravel()], -1)
    idx = np.arange(169).reshape(13, 13)
    adj = np.concatenate([np.stack([idx[:, :-1], idx[:, 1:]], -1).reshape(-1, 2),
                          np.stack([idx[:-1], idx[1:]], -1).reshape(-1, 2)])
    jedges = adj[(adj != 84).all(axis=1)]
    pred = np.vstack([flat, flat[84] + [0.0, 5.0]])
    pred[84] += [0.0, -3.0]
    ok = np.r_[np.ones(169, bool), False]
    for near_shows, labelled in ((False, True), (True, False)):
        near = np.r_[np.ones(169, bool), near_shows]
        labels, _ = label_view(flat, jedges, pred, ok, adj, pred_near=near, warp=False, relabel=False)
        assert bool(labels[84] == 84) is labelled
        assert (labels[np.arange(169) != 84] == np.delete(np.arange(169), 84)).all()
