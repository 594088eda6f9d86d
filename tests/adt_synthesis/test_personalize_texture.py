"""A subject whose neutral scan is coloured gets the texture-flow step on its capture scans:
personalize hands that scan to the registration, and only when it can place it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from adt_synthesis import personalize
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
