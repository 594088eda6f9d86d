"""subject.toml's ``symmetric`` reaches the photo fit: the far half's mirror prior on by
default, off for ``symmetric = false``, and the build says which (pipeline.build_fit)."""

import shutil
from types import SimpleNamespace

import pytest

import fitting.photo.fit_photos as fit_photos
from fitting.photo.symmetry import MIRROR_WEIGHT
from headmodel.resources import package_data_dir
from pipeline.build_fit import fit_neutral
from subject.manifest import read_manifest

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")


@pytest.mark.parametrize("line, weight, said", [("", MIRROR_WEIGHT, "from the near half's mirror image (68 grid nodes)"),
                                               ("symmetric = false\n", 0.0, "the generic head's (symmetric = false)")])
def test_the_subject_s_symmetry_setting_decides_the_mirror_weight(tmp_path, monkeypatch, line, weight, said):
    shutil.copytree(EXAMPLE / "photos", tmp_path / "photos")
    (tmp_path / "subject.toml").write_text('name = "photos"\n\n[neutral]\n' + line +
                                           'photos = { front = "photos/front.jpg", side = "photos/side.jpg" }\n'
                                           'cameras = "photos/cameras.json"\n')
    seen, lines = {}, []

    def fake(scene, fps, *args, **kwargs):
        seen.update(kwargs)
        return SimpleNamespace(scene=scene, metrics={"mirror_targets": 68} if kwargs["mirror_weight"] > 0 else {})

    # replaced where build_fit looks it up (it imports the name from fitting.photo.fit_photos)
    monkeypatch.setattr(fit_photos, "fit_neutral_to_photos", fake)
    fit_neutral(read_manifest(tmp_path), log=lines.append)
    assert seen["mirror_weight"] == weight
    assert any(x.startswith("the far half's depth") and x.endswith(said) for x in lines), lines
