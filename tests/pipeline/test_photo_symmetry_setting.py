"""subject.toml's ``symmetric`` reaches the photo fit: the far half's mirror prior on by
default, off for ``symmetric = false`` (pipeline.build_fit)."""

import shutil

import pytest

import fitting.photo.fit_photos as fit_photos
from fitting.photo.symmetry import MIRROR_WEIGHT
from headmodel.resources import package_data_dir
from pipeline.build_fit import fit_neutral
from subject.manifest import read_manifest

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")


class _Called(Exception):
    pass


@pytest.mark.parametrize("line, weight", [("", MIRROR_WEIGHT), ("symmetric = false\n", 0.0)])
def test_the_subject_s_symmetry_setting_decides_the_mirror_weight(tmp_path, monkeypatch, line, weight):
    shutil.copytree(EXAMPLE / "photos", tmp_path / "photos")
    (tmp_path / "subject.toml").write_text('name = "photos"\n\n[neutral]\n' + line +
                                           'photos = { front = "photos/front.jpg", side = "photos/side.jpg" }\n'
                                           'cameras = "photos/cameras.json"\n')
    seen = {}

    def fake(*args, **kwargs):
        seen.update(kwargs)
        raise _Called

    # replaced where build_fit looks it up (it imports the name from fitting.photo.fit_photos)
    monkeypatch.setattr(fit_photos, "fit_neutral_to_photos", fake)
    with pytest.raises(_Called):
        fit_neutral(read_manifest(tmp_path), log=lambda *_: None)
    assert seen["mirror_weight"] == weight
