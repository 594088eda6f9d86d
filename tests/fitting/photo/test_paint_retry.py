"""A photo fit refused along one paint is tried along the other (fitting.photo.fit_photos):
the default dark-blue test, or the colour found in the photo; refused along both, it is
tried once more on the photos resampled finer (fitting.photo.upscale).  On the second
renderer each of these fits pairs the tries before refuse (docs/photo_study.md, "Two
paints", "Photos resampled finer"); here the refusal is made on purpose, on one synthetic
person, so that what follows it can be seen."""

import json

import imageio.v3 as iio
import numpy as np
import pytest

from headmodel.errors import InputError


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    from headmodel.generic import load_generic_head
    from helpers.photo_truth import photo_subject

    subject, truth = photo_subject(tmp_path_factory.mktemp("retry"), 2)
    scene, fps = load_generic_head()
    board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    return scene, fps, board, imgs, subject


def _fit(photos, **changes):
    from fitting.photo.fit_photos import fit_neutral_to_photos

    scene, fps, board, imgs, subject = photos
    return fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], board, subject / "photos" / "cameras.json",
                                 texture=False, paths=("front.png", "side.png"), **changes)


def _refusing(monkeypatch, times: int) -> list:
    """The fit's last check made to refuse its first ``times`` calls; returns the list of the
    paints each call's fit was along."""
    from fitting.photo import checks, fit_photos

    calls, real = [], checks.check_confidence
    grid = fit_photos._fit_grid

    def along(scene, fps, photos, dets, outlines, o, sec, **kw):
        calls.append({v: d.paint_direction is not None for v, d in dets.items()}
                     | {"width": photos.images["front"].shape[1]})
        return grid(scene, fps, photos, dets, outlines, o, sec, **kw)

    def check(off, sq, names, *a):
        if len(calls) <= times:
            raise InputError(f"refused on purpose ({len(calls)})", path="front.png")
        return real(off, sq, names, *a)

    monkeypatch.setattr(fit_photos, "_fit_grid", along)
    monkeypatch.setattr(fit_photos, "check_confidence", check)
    return calls


def test_a_refused_grid_is_fitted_again_along_the_paint_found_by_its_colour(photos, monkeypatch):
    calls, told = _refusing(monkeypatch, 1), []
    res = _fit(photos, progress=told.append)
    # first along the default blue (its paint is blue), then along the colour found
    w = calls[0]["width"]
    assert calls == [{"front": False, "side": False, "width": w}, {"front": True, "side": True, "width": w}]
    retried = res.metrics["grid_paint_retried"]
    assert retried["paint"] == {"front": "found", "side": "found"}
    assert "refused on purpose (1)" in retried["first_refusal"]
    assert all(p.startswith("found") for p in res.metrics["grid_paint"].values())
    assert res.metrics["confidence"]["headroom"] >= 0
    # the user is told why the fit takes longer, in one line
    assert told == ["front.png: refused on purpose (1); fitting once more along the paint found by its colour"]


def test_refused_along_both_paints_the_photos_are_fitted_resampled_finer(photos, monkeypatch):
    from fitting.photo.upscale import UPSCALE

    calls, told = _refusing(monkeypatch, 2), []
    res = _fit(photos, progress=told.append)
    _, _, _, imgs, subject = photos
    h, w = imgs["front"].shape[:2]
    assert [c["width"] for c in calls] == [w, w, round(UPSCALE * w)]
    assert res.metrics["photo_upscale"] == UPSCALE
    assert res.metrics["grid_paint_retried"]["photo_upscale"] == UPSCALE
    assert told[-1] == f"refused along both paints; fitting once more on the photos resampled {UPSCALE:g} times finer"
    # handed back in the photo's own pixels: the stated K, junctions on the photo, its masks
    stated = json.loads((subject / "photos" / "cameras.json").read_text())["cameras"]
    for v in ("front", "side"):
        assert np.allclose(res.cameras[v].K, np.asarray(stated[v]["K"]), atol=1e-6)
        assert (res.cameras[v].width, res.cameras[v].height) == (imgs[v].shape[1], imgs[v].shape[0])
        assert res.paint[v].shape == imgs[v].shape[:2]
        J = res.junctions[v]
        assert (J >= -0.5).all() and (J[:, 0] <= imgs[v].shape[1]).all() and (J[:, 1] <= imgs[v].shape[0]).all()


def test_when_every_try_is_refused_the_first_refusal_is_told(photos, monkeypatch):
    from fitting.photo.upscale import UPSCALE

    calls = _refusing(monkeypatch, 4)
    with pytest.raises(InputError, match=r"refused on purpose \(1\)") as e:
        _fit(photos)
    # both paints on the photos as they are, then both on the photos resampled finer
    w = calls[0]["width"]
    assert [c["width"] for c in calls] == [w, w, round(UPSCALE * w), round(UPSCALE * w)]
    assert calls[2]["front"] != calls[3]["front"] and "\n" not in str(e.value)


def test_an_accepted_fit_is_not_fitted_again(photos, monkeypatch):
    calls = _refusing(monkeypatch, 0)
    res = _fit(photos)
    assert len(calls) == 1 and "grid_paint_retried" not in res.metrics
    assert np.isfinite(res.metrics["board_reprojection_rms_px"])
