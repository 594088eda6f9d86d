"""The texture-flow step finds skin that slid along the surface from the texture alone, and
leaves skin with no texture, or none that moved, where it was.

A gently curved 120 x 120 mm sheet facing the views (+z); the capture is the same surface
with its skin slid sideways by a smooth bump (so the geometry says nothing) and sampled by
other random points than the neutral scan, as two scans of one texture are.
"""

from __future__ import annotations

import numpy as np

from adt_synthesis.texture_flow import (AttachedTexture, TextureFlowOptions, attach_texture, luminance,
                                        smooth_field, texture_slide)
from helpers.skin_textures import skin_texture
from helpers.sliding_sheet import height, onto_sheet, scan_of, sheet, slide

SLIDE_MM = 2.0


def _run(kind: str, moved: bool = True):
    V, F = sheet()
    tex = skin_texture(V, F, kind, seed=3, per_cm2=3.0)
    neutral_points, neutral_colors = scan_of(V, F, tex, seed=1)
    P, C = scan_of(V, F, tex, seed=2, slide_mm=SLIDE_MM if moved else 0.0)
    attached = attach_texture(V, F, neutral_points, neutral_colors)
    region = np.ones(len(V), bool)
    still = np.zeros(len(V), bool)
    still[(np.abs(V[:, 0]) > 57) | (np.abs(V[:, 1]) > 57)] = True    # the sheet's rim held
    Y, info = texture_slide(V, F, attached, P, luminance(C), region, still, onto_sheet,
                            TextureFlowOptions(views_deg=(0.0,)))
    return V, Y, info


def test_a_slide_the_geometry_cannot_see_is_found_in_a_freckled_texture():
    V, Y, info = _run("freckled")
    truth = slide(V, SLIDE_MM)
    centre = np.linalg.norm(truth, axis=1) > 0.75 * SLIDE_MM
    far = np.linalg.norm(truth, axis=1) < 0.05
    assert info["rounds_kept"] >= 1
    # at the bump's centre most of the 2 mm is recovered, and the still skin stays still
    assert np.linalg.norm(Y[centre] - V[centre] - truth[centre], axis=1).mean() < 0.5
    assert np.linalg.norm(Y[far] - V[far], axis=1).mean() < 0.15


def test_skin_without_texture_is_left_where_it_was():
    V, Y, info = _run("plain")
    assert np.linalg.norm(Y - V, axis=1).max() < 0.3
    assert info["trusted_share"] < 0.05


def test_a_capture_that_did_not_move_is_left_where_it_was():
    V, Y, info = _run("freckled", moved=False)
    assert np.linalg.norm(Y - V, axis=1).mean() < 0.1


def test_the_smooth_field_follows_trusted_offsets_and_holds_the_still_vertices():
    V, F = sheet(step=4.0)
    offsets = np.tile([1.0, 0.0, 0.0], (len(V), 1))
    weights = np.where(V[:, 0] < 0, 1.0, 0.0)                  # only the left half trusted
    still = V[:, 0] > 55
    d = smooth_field(F, offsets, weights, still, smooth=1.0)
    assert np.allclose(d[still], 0.0, atol=1e-3)
    left = V[:, 0] < -20
    assert np.abs(d[left, 0] - 1.0).max() < 0.05 and np.abs(d[:, 1:]).max() < 1e-9
    middle = (V[:, 0] > 10) & (V[:, 0] < 45)                    # untrusted: between the two
    assert np.all((d[middle, 0] > 0.0) & (d[middle, 0] < 1.0))


def test_attached_texture_is_carried_with_the_mesh():
    V, F = sheet()
    pts = np.array([[1.0, 2.0, height(1.0, 2.0)], [-30.0, 40.0, height(-30.0, 40.0)]])
    att = attach_texture(V, F, pts, np.full((2, 3), 0.5))
    assert isinstance(att, AttachedTexture) and len(att.gray) == 2
    shift = np.array([3.0, -1.0, 2.0])
    assert np.allclose(att.carried(V + shift, F), pts + shift, atol=0.05)
    assert len(attach_texture(V, F, pts + [0, 0, 5.0], np.full((2, 3), 0.5)).gray) == 0   # off the skin


def test_no_neutral_points_attach_nothing():
    V, F = sheet()
    none = np.zeros((0, 3))
    assert len(attach_texture(V, F, none, none).tri) == 0


def test_a_capture_too_sparse_for_its_texture_skips_the_step():
    V, F = sheet()
    tex = skin_texture(V, F, "freckled", seed=3, per_cm2=3.0)
    neutral_points, neutral_colors = scan_of(V, F, tex, seed=1)
    P, C = scan_of(V, F, tex, seed=2, n=3000, slide_mm=SLIDE_MM)      # a point every ~2 mm
    Y, info = texture_slide(V, F, attach_texture(V, F, neutral_points, neutral_colors), P, luminance(C),
                            np.ones(len(V), bool), np.zeros(len(V), bool), onto_sheet,
                            TextureFlowOptions(views_deg=(0.0,)))
    assert info["rounds_kept"] == 0 and "too sparse" in info["skipped"]
    assert info["pixel_mm"] > TextureFlowOptions().max_pixel_mm
    assert np.array_equal(Y, V)


def _choice(first_wrong: bool):
    V, F = sheet()
    tex = skin_texture(V, F, "freckled", seed=3, per_cm2=3.0)
    neutral_points, neutral_colors = scan_of(V, F, tex, seed=1)
    P, C = scan_of(V, F, tex, seed=2, slide_mm=SLIDE_MM)
    still = np.zeros(len(V), bool)
    still[(np.abs(V[:, 0]) > 57) | (np.abs(V[:, 1]) > 57)] = True
    # a candidate whose skin slid 12 mm the wrong way: as near the scan as the neutral, 14 mm
    # from the truth at the bump's centre; five rounds from it alone leave 0.9 mm there
    wrong = onto_sheet(V + slide(V, -6.0 * SLIDE_MM))
    first, other = (wrong, V) if first_wrong else (V, wrong)
    Y, info = texture_slide(first, F, attach_texture(V, F, neutral_points, neutral_colors), P, luminance(C),
                            np.ones(len(V), bool), still, onto_sheet, TextureFlowOptions(views_deg=(0.0,)), other=other)
    centre = np.linalg.norm(slide(V, SLIDE_MM), axis=1) > 0.75 * SLIDE_MM
    return np.linalg.norm(Y[centre] - V[centre] - slide(V, SLIDE_MM)[centre], axis=1).mean(), info["choice"]


def test_the_texture_keeps_the_candidate_its_skin_agrees_with():
    err, choice = _choice(first_wrong=True)
    assert choice["switched"] and choice["grey_other"] < choice["grey_first"]
    assert err < 0.5                      # as from the right start alone (the first test)


def test_the_texture_leaves_the_right_candidate_first():
    err, choice = _choice(first_wrong=False)
    assert not choice["switched"] and choice["grey_other"] > choice["grey_first"]
    assert err < 0.5
