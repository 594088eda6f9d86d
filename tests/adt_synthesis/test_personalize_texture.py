"""A subject whose neutral scan is coloured gets the texture-flow step on its capture scans:
personalize hands that scan to the registration, and only when it can place it; one that
says its skin carries painted dots gets the skin-marks step too."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from adt_synthesis import personalize
from adt_synthesis.registration import Registered
from adt_synthesis.skin_marks import MarkOptions
from headmodel import adt as adt_mod
from headmodel.generic import generic_dir, load_generic_head
from subject.manifest import Capture
from headmodel.formats import ply
from headmodel.formats.meshdata import MeshData


def _scan_file(path, colored: bool):
    rng = np.random.default_rng(0)
    P = rng.normal(size=(500, 3)) * 50.0
    ply.write(path, MeshData(P, colors=rng.uniform(size=(500, 3)) if colored else None))
    return path


def _subject(path):
    return SimpleNamespace(units="mm", neutral_scan=path)


def test_a_coloured_neutral_scan_is_the_texture(tmp_path):
    tex = personalize._neutral_texture(_subject(_scan_file(tmp_path / "n.ply", True)),
                                       SimpleNamespace(scan_to_model=np.eye(4)))
    assert tex is not None and tex.colors is not None and len(tex.points) == 500


def test_no_texture_without_colour_a_pose_or_a_neutral_scan(tmp_path):
    plain = _subject(_scan_file(tmp_path / "n.ply", False))
    coloured = _subject(_scan_file(tmp_path / "c.ply", True))
    assert personalize._neutral_texture(plain, SimpleNamespace(scan_to_model=np.eye(4))) is None
    assert personalize._neutral_texture(coloured, SimpleNamespace(scan_to_model=None)) is None
    assert personalize._neutral_texture(_subject(None), SimpleNamespace(scan_to_model=np.eye(4))) is None


def test_the_progress_line_says_what_the_texture_did():
    assert personalize._flow_words({}) == ""
    assert "skipped" in personalize._flow_words({"texture_flow": {"rounds_kept": 0, "skipped": "sparse"}})
    assert "nothing" in personalize._flow_words({"texture_flow": {"rounds_kept": 0}})
    assert "3 rounds (slide up to 2.5 mm)" in personalize._flow_words(
        {"texture_flow": {"rounds_kept": 3, "slide_max_mm": 2.46}})
    assert "other candidate" not in personalize._flow_words(
        {"texture_flow": {"rounds_kept": 3, "slide_max_mm": 2.46, "choice": {"switched": False}}})
    assert "other candidate" in personalize._flow_words(
        {"texture_flow": {"rounds_kept": 3, "slide_max_mm": 2.46, "choice": {"switched": True}}})


def test_the_progress_line_says_what_the_dots_did():
    assert personalize._marks_words({}) == ""
    still = {"neutral_marks": 110, "matched": [39], "significant": [0], "rounds_kept": 0}
    assert personalize._marks_words({"skin_marks": still}) == ", dots: 39 of 110 matched, none moved"
    moved = {"neutral_marks": 110, "matched": [42, 42], "significant": [12, 0], "rounds_kept": 1}
    assert "42 of 110 matched, 12 moved the skin" in personalize._marks_words({"skin_marks": moved})


def test_a_subject_with_painted_dots_registers_its_captures_with_them(monkeypatch):
    scene, fps = load_generic_head()
    fit = SimpleNamespace(scene=scene, fapu=dict(adt_mod.read(generic_dir() / "generic_head.adt").fapu),
                          scan_to_model=np.eye(4), feature_points=fps, vertex_colors=None)
    caps = (Capture(Path("/x/open_jaw_512_scan.ply"), "fap", 3, "open_jaw", 512.0),)
    asked = []

    def fake_scan(neutral, scan, **options):
        asked.append(options.get("marks"))
        return Registered({"Face": scene.node("Face").points}, {"scan_to_fit_mm": {"median": 0.1},
                                                               "registration": "normal"})
    monkeypatch.setattr(personalize, "register_scan", fake_scan)
    for marks in (True, False):
        subject = SimpleNamespace(units="mm", captures=caps, neutral_export=None, neutral_scan=None, temporal=None,
                                  marks=marks)
        personalize.personalized_adt(subject, fit, log=lambda *_: None, read={str(caps[0].file): ("scan", None)})
    assert isinstance(asked[0], MarkOptions) and asked[1] is None
