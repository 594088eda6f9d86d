"""The head's outline in a photo and the occluding-contour term of the photo fit."""

import numpy as np
import pytest

from fitting.photo.outline import (background, contour_vertices, head_mask, lined_area, outline_constraints,
                                   outline_distance, outline_offsets, photo_outline, smooth_mask, thin_lines)
from fitting.photo.triangulate import deform
from headmodel.camera import Camera


def _wall(h=600, w=800):
    """A plain wall lit unevenly: 30 levels brighter at the top than at the bottom."""
    y = np.linspace(0, 1, h)[:, None, None]
    return np.repeat(np.repeat((np.array([175.0, 170.0, 168.0]) - 30.0 * y), w, axis=1), 1, axis=2)


def _ellipse(h, w, c=(400, 300), ax=(150, 200)):
    yy, xx = np.mgrid[0:h, 0:w]
    return ((xx - c[0]) / ax[0]) ** 2 + ((yy - c[1]) / ax[1]) ** 2 <= 1.0


def test_head_mask_follows_the_head_on_an_unevenly_lit_wall_and_leaves_the_board_out():
    img = _wall()
    head = _ellipse(*img.shape[:2])
    img[head] = (190, 140, 120)
    # the jaw in shade: 20 levels off the wall behind it, less than the wall's own top-to-bottom
    # change, so one wall colour would cut it off
    yy = np.mgrid[0:600, 0:800][0]
    jaw = head & (yy > 420)
    img[jaw] = _wall()[jaw] + np.array([14.0, -8.0, -12.0])
    img[130:170, 360:440] = (30, 35, 90)                        # paint
    board = np.zeros(img.shape[:2], bool)
    board[420:590, 600:770] = True                               # the board, apart from the head
    img[board] = 245
    rng = np.random.default_rng(1)
    img = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    paint = np.zeros(img.shape[:2], bool)
    paint[130:170, 360:440] = True
    quad = np.array([[600, 420], [769, 420], [769, 589], [600, 589]], float)
    m = head_mask(img, quad, paint)
    assert not (m & board).any()
    assert (m ^ head).sum() / head.sum() < 0.01
    assert m[jaw].mean() > 0.99
    o = photo_outline(img, quad, paint)
    assert not o.trusted[board].any() and o.trusted[300, 400]


def test_the_wall_model_follows_uneven_light_and_ignores_what_reaches_the_border():
    img = _wall()
    img[200:600, 300:500] = (200, 120, 90)                        # a neck down to the bottom edge
    bg = background(img)
    assert np.abs(bg - _wall()).max() < 1.0


def test_a_shirt_along_the_bottom_and_the_sides_is_not_taken_for_the_wall():
    """Shoulders in a shirt fill the bottom edge and the lower sides (here 60 % of the border
    below the middle): the wall model starts from the upper half and stays the wall's, and
    the head stands out of it (before, the shirt bent the wall model and raised the noise
    estimate until nothing was foreground)."""
    img = _wall()
    head = _ellipse(*img.shape[:2], c=(400, 230), ax=(120, 160))
    img[head] = (190, 140, 120)
    img[380:600, 0:800] = (40, 60, 25)                          # a dark green shirt, edge to edge
    img[380:420, 330:470] = (185, 135, 118)                     # the neck above the collar
    rng = np.random.default_rng(2)
    noisy = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    bg = background(noisy.astype(np.float32))
    assert np.abs(bg[:380] - _wall()[:380]).max() < 3.0
    m = head_mask(noisy)
    assert m[head].mean() > 0.99


@pytest.mark.parametrize("other", ["shadow", "shirt"])
def test_before_the_paint_is_known_the_head_is_the_part_with_the_grid(other):
    """A head smaller than what else stands off the wall: its soft shadow on the wall (seen
    in a side photo with the key light behind the camera) or a shirt the board cuts off from
    the neck.  The largest part was taken, and the paint was then looked for on the shadow
    or the shirt (the second renderer's seeds 8 and 18: 'the painted grid was not found')."""
    img = _wall()
    head = _ellipse(*img.shape[:2], c=(250, 250), ax=(90, 120))
    img[head] = (70, 45, 35)                                    # dark skin
    yy, xx = np.mgrid[0:600, 0:800]
    lines = head & ((xx % 22 < 3) | (yy % 22 < 3))
    img[lines] = (235, 230, 225)                                # a light grid painted on
    if other == "shadow":
        r = np.hypot(xx - 580, yy - 380) / 190.0
        img = img - (60.0 * np.exp(-r ** 2))[..., None] * (r < 1.6)[..., None]
        part = r < 1.0
    else:
        part = (yy > 400) & (xx > 350)
        img[part] = (50, 60, 160)
    rng = np.random.default_rng(3)
    noisy = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    assert part.sum() > head.sum()
    m = head_mask(noisy)
    assert m[head].mean() > 0.95 and m[part & ~head].mean() < 0.05


def test_a_board_held_in_front_of_the_chest_stays_out_of_the_head():
    """The board inside the shirt is a hole in the head-and-shirt part once it is cut out, and
    filling the part's holes (eyes, hair the wall's colour) put it back."""
    img = _wall()
    head = _ellipse(*img.shape[:2], c=(400, 200), ax=(100, 130))
    img[head] = (190, 140, 120)
    img[300:600, 200:600] = (40, 60, 25)                        # the shirt, joined to the head
    img[400:520, 330:470] = 245                                  # the board on the chest
    noisy = np.clip(img + np.random.default_rng(4).normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
    quad = np.array([[330, 400], [469, 400], [469, 519], [330, 519]], float)
    m = head_mask(noisy, quad)
    assert m[head].mean() > 0.99 and not m[400:520, 330:470].any()


def test_junctions_can_be_only_where_lines_show():
    """A dark bluish shirt's sensor noise passes a dark-blue paint test pixel by pixel (the
    second renderer's seed 21: 934 of a side photo's 1081 junctions there); no line of any
    colour shows on it, while every crossing of a painted grid, thin or thick, lies on them."""
    img = _wall()
    yy, xx = np.mgrid[0:600, 0:800]
    face = (xx > 100) & (xx < 380) & (yy > 60) & (yy < 400)
    img[face] = (200, 150, 125)
    for w, x0 in ((2, 100), (4, 240)):                          # 2 px and 4 px lines
        part = face & (xx >= x0) & (xx < x0 + 140)
        img[part & (((xx - x0) % 24 < w) | (yy % 24 < w))] = (30, 35, 90)
    shirt = (yy > 420) & (xx > 420)
    rng = np.random.default_rng(5)
    img[shirt] = (18, 20, 34)
    noisy = np.clip(img + rng.normal(0, 4.0, img.shape), 0, 255).astype(np.uint8)
    ok = lined_area(thin_lines(noisy))
    cross = np.stack(np.meshgrid(np.arange(112, 380, 24), np.arange(72, 400, 24)), -1).reshape(-1, 2)
    assert ok[cross[:, 1], cross[:, 0]].all()
    assert ok[shirt].mean() < 0.01 and ok[:40, 450:].mean() < 0.01


def test_outline_offsets_find_the_edge_at_sub_pixel_precision():
    disc = _ellipse(600, 800, (400.0, 300.0), (100.0, 100.0))
    sm = smooth_mask(disc)
    a = np.radians([0, 30, 100, 200, 290])
    n2 = np.stack([np.cos(a), np.sin(a)], axis=1)
    uv = np.array([400.0, 300.0]) + 92.0 * n2
    s = outline_offsets(sm, uv, n2, max_px=15.0)
    assert np.allclose(s, 8.0, atol=0.6)
    assert np.isnan(outline_offsets(sm, np.array([[400.0, 300.0]]), n2[:1], max_px=15.0)).all()


def _sphere(r=50.0):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(radius=r, resolution=40)
    return np.asarray(m.vertices, np.float64), np.asarray(m.triangles, np.int64)


def _silhouette(cam, V, F):
    """(H, W) bool pixels whose ray hits the mesh."""
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(V.astype(np.float32), F.astype(np.uint32))
    yy, xx = np.mgrid[0:cam.height, 0:cam.width]
    uv = np.stack([xx.ravel(), yy.ravel()], axis=1).astype(np.float64)
    d = np.linalg.solve(cam.K, np.vstack([uv.T, np.ones(len(uv))])).T @ cam.R
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = np.concatenate([np.repeat(cam.center[None], len(uv), 0), d], axis=1).astype(np.float32)
    return np.isfinite(rs.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()).reshape(cam.height, cam.width)


@pytest.fixture(scope="module")
def scene():
    V, F = _sphere()
    cams = {"front": Camera.look_at([0, 0, 700.0], [0, 0, 0], size=(640, 480), fov_y_deg=22.0),
            "side": Camera.look_at([700.0, 0, 0], [0, 0, 0], size=(640, 480), fov_y_deg=22.0)}
    truth = V * np.array([1.12, 0.95, 1.06])                    # wider, shorter, deeper
    outlines = {}
    for v, c in cams.items():
        m = _silhouette(c, truth, F)
        outlines[v] = type("O", (), {"mask": m, "smooth": smooth_mask(m), "trusted": np.ones(m.shape, bool)})()
    return V, F, cams, truth, outlines


def test_contour_vertices_lie_on_the_models_silhouette(scene):
    from headmodel.geometry import vertex_normals

    V, F, cams, _, _ = scene
    N = vertex_normals(V, F)
    idx, uv, n2, sil = contour_vertices(cams["front"], V, N, (V, F), np.ones(len(V), bool))
    assert len(idx) > 40
    # seen from +z the contour of a sphere is its equator in z = 0, pointing outwards
    assert np.abs(V[idx, 2]).max() < 0.3 * 50
    r2 = uv - cams["front"].K[:2, 2]
    assert (np.sum(r2 * n2, axis=1) / np.linalg.norm(r2, axis=1) > 0.95).all()
    assert (sil >= -1.0).all() and (sil <= 2.5).all()
    # a vertex hidden behind another part is not on the silhouette
    screen = (V * 1.3 + np.array([0, 0, 30.0]), F)
    Vo = np.concatenate([V, screen[0]])
    Fo = np.concatenate([F, F + len(V)])
    assert len(contour_vertices(cams["front"], V, N, (Vo, Fo), np.ones(len(V), bool))[0]) == 0


def test_the_contour_term_pulls_the_silhouette_onto_the_outline(scene):
    from headmodel.geometry import vertex_normals

    V, F, cams, truth, outlines = scene
    allowed = np.ones(len(V), bool)
    before = outline_distance(cams, outlines, V, vertex_normals(V, F), (V, F), allowed)
    Vc = V.copy()
    for _ in range(4):
        idx, tgt, ray, _ = outline_constraints(cams, outlines, Vc, vertex_normals(Vc, F), (Vc, F), allowed, 30.0)
        Vc = deform(V, F, idx, tgt, ray, np.full(len(idx), 0.3))
    after = outline_distance(cams, outlines, Vc, vertex_normals(Vc, F), (Vc, F), allowed)
    for v in cams:
        assert before[v]["median"] > 2.0
        assert after[v]["median"] < 0.35 * before[v]["median"]
    # the extents the outlines show (x from the front, z from the side, y from both) are met
    ext = Vc.max(axis=0) - Vc.min(axis=0)
    want = truth.max(axis=0) - truth.min(axis=0)
    assert np.abs(ext - want).max() < 0.35 * np.abs((V.max(0) - V.min(0)) - want).max()
