"""Texture from photos: texel tracing, paint removal, blending by viewing angle."""

import numpy as np

from fitting.photo.texture import photo_texture, remove_paint, texel_colors_at_vertices, texel_surface
from headmodel.camera import Camera
from headmodel.scenegraph import IndexedFaceSet


def test_texel_surface_covers_the_uv_triangles_with_valid_barycentrics():
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    tri, bary = texel_surface(uv, tris, 64)
    covered = tri >= 0
    assert abs(covered.mean() - 0.64) < 0.05
    assert np.allclose(bary[covered].sum(axis=1), 1) and (bary[covered] >= -1e-6).all()
    # texel (row r, col c) is at u = (c + 0.5) / 64, v = 1 - (r + 0.5) / 64
    assert tri[40, 40] == 0 and tri[20, 20] == 1 and tri[0, 0] == -1
    r, c = np.nonzero(covered)
    back = np.einsum("nk,nkc->nc", bary[r, c], uv[tris[tri[r, c]]])
    assert np.allclose(back, np.stack([(c + 0.5) / 64, 1 - (r + 0.5) / 64], 1), atol=1e-9)


def test_remove_paint_leaves_skin():
    img = np.full((60, 60, 3), (200, 150, 120), np.uint8)
    paint = np.zeros((60, 60), bool)
    paint[:, 29:32] = True
    img[paint] = (15, 20, 70)
    img[:, 28] = (110, 90, 100)                         # anti-aliased border, not in the mask
    out = remove_paint(img, paint)
    band = out[:, 26:34].astype(float)
    assert np.abs(band - [200, 150, 120]).max() < 30


def _quad_face(z: float = 0.0):
    V = np.array([[-50.0, -50, z], [50, -50, z], [50, 50, z], [-50, 50, z]])
    ifs = IndexedFaceSet("Face", V, [4], [0, 1, 2, 3], tex_points=np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))
    return ifs, V


def test_photo_texture_blends_views_by_angle_and_reads_back_at_vertices():
    ifs, V = _quad_face()
    # a camera straight on (red photo) and one at 70 degrees (blue photo)
    front = Camera.look_at([0, 0, 400.0], [0, 0, 0], size=(300, 300), fov_y_deg=40.0)
    a = np.radians(70)
    oblique = Camera.look_at([400 * np.sin(a), 0, 400 * np.cos(a)], [0, 0, 0], size=(300, 300), fov_y_deg=40.0)
    imgs = {"front": np.full((300, 300, 3), (220, 30, 30), np.uint8),
            "oblique": np.full((300, 300, 3), (30, 30, 220), np.uint8)}
    tex = photo_texture(ifs, V, {"front": front, "oblique": oblique}, imgs, size=64, min_cos=0.1)
    c = tex[32, 32].astype(float)
    w_f, w_o = 1.0, np.cos(a) ** 2                       # weights: squared cosines
    expect = (w_f * np.array([220, 30, 30]) + w_o * np.array([30, 30, 220])) / (w_f + w_o)
    assert np.abs(c - expect).max() < 6
    cols = texel_colors_at_vertices(ifs, tex)
    assert cols.shape == (4, 3) and np.abs(cols * 255 - expect).max() < 10


def test_unseen_texels_are_filled_from_seen_ones():
    ifs, V = _quad_face()
    cam = Camera.look_at([0, 0, 400.0], [0, 0, 0], size=(300, 300), fov_y_deg=40.0)
    img = np.full((300, 300, 3), (180, 140, 110), np.uint8)
    # a camera that sees only the left part: the right texels must be filled, not black
    img[:, 150:] = 0
    half = Camera(cam.K, cam.R, cam.t, 150, 300)
    tex = photo_texture(ifs, V, {"front": half}, {"front": img[:, :150]}, size=64)
    assert (tex.reshape(-1, 3).min(axis=0) > 100).all()
