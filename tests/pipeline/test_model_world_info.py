"""The fitted model's WorldInfo names the model and its subject and keeps only statements
that hold for the fitted head (not the generic head's, which the fit copies)."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from headmodel.formats import vrml97
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform, polygons_from_faces

GENERIC_INFO = ["HeadForge generic head, built from the MakeHuman hm08 assets (CC0)",
                "units mm; y up, face looks along +z, +x is the face's own left; origin at feature point 7.1"]


def _scene(pivot):
    """The generic head's shape of tree: HeadX > HeadY > HeadZ pivoting about 7.1, with a Face."""
    face = IndexedFaceSet("Face", np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), *polygons_from_faces(np.array([[0, 1, 2]])))
    z = Transform("HeadZ", [Shape("FaceShape", face)], center=pivot)
    return Scene([Transform("HeadX", [Transform("HeadY", [z], center=pivot)], center=pivot)],
                 info=list(GENERIC_INFO), title="HeadForge generic head")


def test_fitted_world_info_names_the_model_and_drops_the_origin_claim(tmp_path):
    from pipeline.build_fit import set_world_info

    scene = _scene([-0.86, -0.08, -0.86])                 # where a fit moved 7.1 in one example
    set_world_info(scene, "alice", "alice_2024", "the neutral scan scan/neutral.ply")
    vrml97.write(scene, tmp_path / "alice.wrl")
    back = vrml97.read(tmp_path / "alice.wrl")
    assert back.title == "HeadForge model alice, fitted from alice_2024"
    text = " | ".join(back.info)
    assert "generic head" not in back.title and "origin at feature point 7.1" not in text
    assert "scan/neutral.ply" in text and "(-0.86, -0.08, -0.86)" in text
    assert any(line.startswith("units mm; y up") for line in back.info)


def test_origin_claim_kept_when_it_holds():
    from pipeline.build_fit import set_world_info

    scene = _scene([0.0, 0.0, 0.0])
    set_world_info(scene, "g", "g", "x")
    assert any(line.endswith("origin at feature point 7.1") for line in scene.info)


def test_fit_neutral_sets_the_world_info(monkeypatch, tmp_path):
    """The build's neutral stage, with the fit itself replaced by a small scene."""
    from pipeline import build_fit

    monkeypatch.setattr(build_fit, "load_generic_head", lambda: (_scene([0, 0, 0]), {}))
    monkeypatch.setattr(build_fit, "generic_regions", lambda: {"face": None})
    fitted = build_fit.NeutralFit(_scene([1.0, 2.0, 3.0]), {}, {}, np.eye(4), {})
    monkeypatch.setattr(build_fit, "_fit_scan", lambda *a: fitted)
    root = tmp_path / "bob_folder"
    subject = SimpleNamespace(name="bob", root=root, neutral_scan=root / "scan" / "neutral.ply")
    fit = build_fit.fit_neutral(subject, log=lambda *_: None)
    assert fit.scene.title == "HeadForge model bob, fitted from bob_folder"
    assert fit.scene.info != GENERIC_INFO and "(1.00, 2.00, 3.00)" in fit.scene.info[-1]
    assert Path("scan/neutral.ply").as_posix() in fit.scene.info[0]
