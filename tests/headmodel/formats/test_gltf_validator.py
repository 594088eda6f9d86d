"""The Khronos glTF validator (npm gltf-validator, through node: ``helpers.gltf_validation``) on
exported files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from helpers.gltf_validation import gltf_validator, issues_text

from headmodel.generic import generic_dir

MODEL = generic_dir()


@pytest.fixture(scope="module")
def validate():
    return gltf_validator()


def _export(tmp_path: Path, name: str, *args) -> Path:
    out = tmp_path / name
    p = subprocess.run([sys.executable, "-m", "pipeline", "export", str(MODEL), "-o", str(out), *map(str, args)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return out


def test_static_glb_has_no_errors_or_warnings(validate, tmp_path):
    report = validate(_export(tmp_path, "head.glb"))
    assert report["issues"]["numErrors"] == 0, issues_text(report)
    assert report["issues"]["numWarnings"] == 0, issues_text(report)
    info = report["info"]
    assert info["hasMorphTargets"] and info["hasTextures"] and info["animationCount"] == 0


def test_animated_glb_from_a_script_has_no_errors(validate, tmp_path):
    script = tmp_path / "talk.txt"
    script.write_text("duration 3 s\njoy 0.8 from 0.5 s for 1 s\nblink at 1.2 s\nnod at 1.5 s\n"
                      "turn 0.2 at 2 s\nvisemes from 0.3 s: PP 0.12 aa 0.2 ou 0.15\n")
    report = validate(_export(tmp_path, "talk.glb", "--script", script))
    assert report["issues"]["numErrors"] == 0, issues_text(report)
    assert report["issues"]["numWarnings"] == 0, issues_text(report)
    assert report["info"]["animationCount"] == 1


def test_dense_targets_validate_too(validate, tmp_path):
    report = validate(_export(tmp_path, "dense.glb", "--sparse", "never"))
    assert report["issues"]["numErrors"] == 0, issues_text(report)


def test_arkit_targets_and_a_live_link_take_validate(validate, tmp_path):
    from headmodel.arkit import ARKIT_NAMES
    take = tmp_path / "take.csv"
    header = ["Timecode", "BlendShapeCount"] + [k[0].upper() + k[1:] for k in ARKIT_NAMES] + ["HeadYaw"]
    rows = [",".join(header)] + [",".join([f"00:00:00:{i:02d}.0", "61"] + [f"{(i + k) % 7 / 7:g}" for k in range(52)]
                                          + ["0.1"]) for i in range(10)]
    take.write_text("\n".join(rows) + "\n")
    report = validate(_export(tmp_path, "ark.glb", "--arkit", "--arkit-csv", take))
    assert report["issues"]["numErrors"] == 0, issues_text(report)
    assert report["issues"]["numWarnings"] == 0, issues_text(report)
