"""Photos resampled finer and their pixels mapped back (fitting.photo.upscale)."""

import numpy as np
import pytest

from fitting.photo.upscale import (camera_downscaled, mask_downscaled, pixel_map, points_downscaled,
                                   upscaled_photos)
from headmodel.camera import Camera


@pytest.mark.parametrize("s", [1.5, 2.0])
def test_a_dot_lands_where_the_pixel_map_puts_it(s):
    img = np.zeros((60, 80, 3), np.uint8)
    img[20:23, 30:33] = 255                                   # a dot centred on (31, 21)
    out, _ = upscaled_photos({"v": img}, None, s)
    big = out["v"][..., 0].astype(float)
    ys, xs = np.nonzero(big > 0)
    w = big[ys, xs]
    centre = np.array([(xs * w).sum() / w.sum(), (ys * w).sum() / w.sum()])
    assert np.allclose(centre, (pixel_map(s) @ [31.0, 21.0, 1.0])[:2], atol=0.05)
    assert np.allclose(points_downscaled(centre[None], s)[0], [31.0, 21.0], atol=0.05 / s)


def test_a_stated_camera_is_moved_to_the_finer_pixels_and_back():
    K = np.array([[2000.0, 0, 999.5], [0, 2000.0, 749.5], [0, 0, 1]])
    cams = {"cameras": {"front": {"K": K.tolist(), "dist": [0.0] * 5, "width": 2000, "height": 1500}}}
    imgs, moved = upscaled_photos({"front": np.zeros((1500, 2000, 3), np.uint8)}, cams, 1.5)
    assert imgs["front"].shape == (2250, 3000, 3)
    K2 = np.asarray(moved["cameras"]["front"]["K"])
    assert np.allclose(K2[:2, 2], [1499.5, 1124.5]) and np.isclose(K2[0, 0], 3000.0)
    assert (moved["cameras"]["front"]["width"], moved["cameras"]["front"]["height"]) == (3000, 2250)
    assert cams["cameras"]["front"]["K"] == K.tolist()          # the caller's dict is left as it was
    cam = Camera(K2, np.eye(3), np.array([0.0, 0.0, 1000.0]), 3000, 2250, 10.0, 5000.0)
    back = camera_downscaled(cam, 1.5, (2000, 1500))
    assert np.allclose(back.K, K) and (back.width, back.height) == (2000, 1500)
    X = np.array([[30.0, -20.0, 50.0]])
    assert np.allclose(back.project(X)[0], points_downscaled(cam.project(X)[0], 1.5))


def test_a_mask_is_brought_back_to_the_photo():
    m = np.zeros((300, 450), bool)
    m[90:150, 150:240] = True
    small = mask_downscaled(m, (200, 300))
    assert small.shape == (200, 300)
    assert small[60:100, 100:160].mean() > 0.95 and not small[:50].any()
