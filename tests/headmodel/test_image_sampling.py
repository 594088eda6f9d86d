"""headmodel.image_sampling: bilinear samples at pixel positions, clamped or with a value off the image."""

import numpy as np
import pytest

from headmodel.image_sampling import sample_bilinear, texture_pixels


def _image(dtype, channels):
    rng = np.random.default_rng(3)
    shape = (4, 5) if channels is None else (4, 5, channels)
    return (rng.random(shape) * 255).astype(dtype)


@pytest.mark.parametrize("dtype", [np.uint8, np.float32, np.float64])
@pytest.mark.parametrize("channels", [None, 3])
def test_pixel_centres_give_the_pixel_values_exactly(dtype, channels):
    img = _image(dtype, channels)
    rows, cols = np.mgrid[0:4, 0:5]
    v = sample_bilinear(img, cols.ravel().astype(float), rows.ravel().astype(float))
    assert v.dtype == np.float64 and v.shape == (20,) + img.shape[2:]
    assert np.array_equal(v, img.reshape(20, *img.shape[2:]).astype(np.float64))


def test_between_pixels_each_channel_blends_linearly():
    img = np.zeros((2, 2, 2))
    img[:, 1, 0] = 10.0                        # channel 0 ramps along x, channel 1 along y
    img[1, :, 1] = 4.0
    v = sample_bilinear(img, np.array([0.25, 0.5]), np.array([0.5, 0.75]))
    assert np.allclose(v, [[2.5, 2.0], [5.0, 3.0]])


def test_positions_off_the_image_clamp_to_its_edge_pixels():
    img = _image(np.float64, None)
    v = sample_bilinear(img, np.array([-7.0, 100.0, 2.0, -np.inf]), np.array([1.0, 3.0, -0.5, np.inf]))
    assert np.array_equal(v, [img[1, 0], img[3, 4], img[0, 2], img[3, 0]])


def test_an_outside_value_replaces_samples_off_the_image_only():
    img = _image(np.float32, None)
    x = np.array([0.0, 4.0, 3.5, -1e-9, 4.0 + 1e-9, 1.0, np.nan])
    y = np.array([0.0, 3.0, 2.5, 1.0, 1.0, 3.5, 1.0])
    v = sample_bilinear(img, x, y, outside=30.0)
    assert np.array_equal(v[:3], sample_bilinear(img, x[:3], y[:3]))   # up to the last pixel centre
    assert np.all(v[3:] == 30.0)
    rgb = sample_bilinear(_image(np.uint8, 3), x, y, outside=-1.0)
    assert rgb.shape == (7, 3) and np.all(rgb[3:] == -1.0)


def test_nan_positions_are_an_error_when_clamping():
    with pytest.raises(ValueError, match="NaN"):
        sample_bilinear(np.zeros((2, 2)), np.array([np.nan]), np.array([0.0]))


def test_texture_coordinates_put_the_origin_at_the_bottom_left_corner():
    x, y = texture_pixels(np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5]]), (4, 8, 3))
    assert np.array_equal(x, [-0.5, 7.5, 3.5]) and np.array_equal(y, [3.5, -0.5, 1.5])
