"""Baking per-vertex scan colours into the Face's texture layout."""

import numpy as np

from fitting.photo.texture_bake import bake_corner_colors, fill_empty_texels

UV = np.array([[0, 0], [1, 0], [0, 1], [1, 1.0]])
TRIS = np.array([[0, 1, 2], [1, 3, 2]])
COL = np.array([[[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 0], [1, 1, 1], [0, 0, 1]]], float)


def test_corner_colours_land_where_their_uv_says_with_v_up():
    img, covered = bake_corner_colors(UV, TRIS, COL, size=64)
    assert covered.all()
    assert img[63, 0].argmax() == 0 and img[0, 0].argmax() == 2 and img[63, 63].argmax() == 1
    assert (img[0, 63] > 240).all()                                   # the white corner (1, 1)
    mid = img[32, 16].astype(float)                                   # inside the first triangle
    assert np.all(mid > 20) and np.all(mid < 235)


def test_uncovered_texels_keep_the_fallback_and_seams_are_filled():
    base = np.full((64, 64, 3), 7, np.uint8)
    img, covered = bake_corner_colors(UV * 0.5, TRIS, COL, size=64, fallback=base)
    assert abs(covered.mean() - 0.25) < 0.03 and (img[~covered] == 7).all()
    filled = fill_empty_texels(bake_corner_colors(UV * 0.5, TRIS, COL, size=64)[0], covered, margin=4)
    assert filled[30, 20].max() > 0 and filled[5, 60].max() == 0      # near the island / far away
