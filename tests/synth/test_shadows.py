"""Cast shadows of the synthetic photos' key light (synth.shadows, PhotoSettings.shadows)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from synth import photos
from synth.photos import PhotoSettings, make_photos
from synth.shadows import key_light_visibility, light_disc_directions
from helpers.synth_people import painted_person

SIZE = (1000, 750)           # the shadow is what is measured, not the board


def test_disc_directions_spread_over_the_light():
    d = np.array([0.3, 0.5, 0.8])
    dirs = light_disc_directions(d, radius_deg=5.0, rays=8)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0)
    ang = np.degrees(np.arccos(np.clip(dirs @ (d / np.linalg.norm(d)), -1, 1)))
    assert ang.max() <= 5.0 + 1e-9 and ang.min() < 2.0 and len(np.unique(np.round(ang, 6))) == 8
    np.testing.assert_allclose(light_disc_directions(d, radius_deg=0.0, rays=8), [d / np.linalg.norm(d)])


def test_a_square_shades_the_floor_below_it():
    """Floor points under a 20 mm square held 10 mm above it, lit from straight above: dark;
    beyond its edge: lit; a light of 20 deg radius leaves a penumbra ~7 mm wide (10 tan 20)
    across the edge."""
    sq = np.array([[-10, -10, 10], [10, -10, 10], [10, 10, 10], [-10, 10, 10]], float)
    meshes = [(sq, np.array([[0, 1, 2], [0, 2, 3]]))]
    x = np.linspace(-20, 20, 81)
    P = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    n = np.tile([0.0, 0.0, 1.0], (len(x), 1))
    hard = key_light_visibility(meshes, P, n, (0, 0, 1))
    assert (hard[np.abs(x) < 9.5] == 0).all() and (hard[np.abs(x) > 10.5] == 1).all()
    soft = key_light_visibility(meshes, P, n, (0, 0, 1), radius_deg=20.0, rays=32, pixel=np.arange(len(x)))
    assert (soft[np.abs(x) < 5] == 0).all() and (soft[np.abs(x) > 15] == 1).all()
    edge = (np.abs(x) > 8) & (np.abs(x) < 12)
    assert ((soft[edge] > 0.05) & (soft[edge] < 0.95)).mean() > 0.6, soft[edge]
    # a point facing away from the light is left to the Lambert term
    assert key_light_visibility(meshes, P[:1], -n[:1], (0, 0, 1))[0] == 1.0


@pytest.fixture(scope="module")
def person():
    return painted_person()


def _shot(person, monkeypatch, **kw):
    g, truth, grid, _ = person
    # a key light 60 deg to the face's left, 15 deg up: the nose's shadow falls on the right cheek
    a, e = np.radians(60.0), np.radians(15.0)
    d = (np.sin(a) * np.cos(e), np.sin(e), np.cos(a) * np.cos(e))
    light = photos.Light
    monkeypatch.setattr(photos, "Light", lambda **k: light(**{**k, "direction": d}))
    return make_photos(truth, grid, np.random.default_rng(22), replace(PhotoSettings(size=SIZE), **kw),
                       face=g.face, base_dir=g.base_dir)


def _cheek_means(ph, tip) -> tuple[float, float]:
    """Mean luminance (8-bit) of the Face's pixels in a box beside the nose on the face's right
    (away from the light) and the same box on its left."""
    cam, lum = ph.cameras["front"], ph.images["front"].astype(np.float64).mean(axis=2)
    out = []
    for side in (-1, 1):
        uv, _ = cam.project(np.array([tip + [side * 45, 25, -20], tip + [0, -15, -20]]))
        (u0, u1), (v0, v1) = (sorted(uv[:, k].astype(int)) for k in (0, 1))
        out.append(float(lum[v0:v1, u0:u1][ph.face_pixels["front"][v0:v1, u0:u1]].mean()))
    return out[0], out[1]


def test_a_side_light_shades_the_far_cheek_and_not_the_near_one(person, monkeypatch):
    tip = person[3]
    far0, near0 = _cheek_means(_shot(person, monkeypatch), tip)
    far1, near1 = _cheek_means(_shot(person, monkeypatch, shadows=True), tip)
    far2, _ = _cheek_means(_shot(person, monkeypatch, shadows=True, light_radius_deg=4.0), tip)
    # seed 21/22: the far box 62.3 levels without shadows, 59.1 with (the nose's shadow covers
    # a strip of it); the near box 100.8 both ways (the lit side has nothing to shade it)
    assert far1 < far0 - 2.0 and far2 < far0 - 2.0, (far0, far1, far2)
    assert abs(near1 - near0) < 0.5, (near0, near1)


def test_the_default_casts_no_shadow_and_is_unchanged(person, monkeypatch):
    """Shadows are off by default, and without them the light's radius changes nothing (the
    photos of every existing study stay byte for byte what they were)."""
    assert PhotoSettings().shadows is False
    a = _shot(person, monkeypatch)
    b = _shot(person, monkeypatch, light_radius_deg=6.0)
    c = _shot(person, monkeypatch, shadows=True)
    for v in ("front", "side"):
        assert np.array_equal(a.images[v], b.images[v]), v
        assert not np.array_equal(a.images[v], c.images[v]), v
    assert "shadows" not in a.info and c.info["shadows"] == {"light_radius_deg": 0.0}
