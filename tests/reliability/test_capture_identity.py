"""A capture of someone else (or of the same person with another haircut) is left out with a
warning naming it and the measured difference, recorded in metrics; refused with strict; the
person's own captures all pass."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from adt_synthesis.capture_identity import (CaptureIdentityWarning, IdentityOptions, export_difference,
                                            identity_verdict, still_masks)
from headmodel.errors import InputError
from headmodel.resources import package_data_dir

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")
JAW = "captures/open_jaw_1080.obj"


def _need_example():
    if not (EXAMPLE / "subject.toml").is_file():
        pytest.skip("the example subject is missing from pipeline/data/examples")


def _scaled_export(path: Path, unit_mm: float):
    from adt_synthesis.registration import read_export

    scene = read_export(path)
    for ifs in scene.meshes().values():
        ifs.points = ifs.points * unit_mm
    return scene


def _other_person_export(path: Path, like: Path) -> None:
    """A second synthetic person's neutral (MakeHuman identity, seed 5), written as ``like``
    is written (units, OBJ digits): another person's capture."""
    from headmodel.formats import obj
    from synth.captures import export_scene
    from headmodel.makehuman.generic import load_generic
    from headmodel.makehuman.identity import make_identity

    scene, _ = make_identity(np.random.default_rng(5), load_generic())
    obj.write(path, export_scene(scene, 1000.0), digits=6)


def _new_haircut(path: Path, unit_mm: float, mm: float = 4.0) -> None:
    """The same person's capture with the hair ``mm`` fuller (pushed out from its centre)."""
    from headmodel.formats import obj

    from adt_synthesis.registration import read_export

    scene = read_export(path)
    hair = scene.node("Hair")
    v = hair.points - hair.points.mean(axis=0)
    hair.points = hair.points + (mm / unit_mm) * v / np.linalg.norm(v, axis=1, keepdims=True)
    obj.write(path, scene, digits=6)


@pytest.fixture(scope="module")
def masks():
    from headmodel.generic import generic_regions, load_generic_head

    return still_masks(generic_regions(), load_generic_head()[0])


def test_the_persons_own_captures_pass(masks):
    _need_example()
    ref = _scaled_export(EXAMPLE / "captures" / "neutral.obj", 1000.0)
    for f in sorted((EXAMPLE / "captures").glob("*.obj")):
        m = export_difference(ref, _scaled_export(f, 1000.0), masks)
        assert m["still_median_mm"] < 0.2, (f.name, m)        # joy, the largest, measures 0.10
        assert identity_verdict(m, IdentityOptions()) is None


def test_another_person_is_named_with_the_difference(tmp_path, masks):
    _need_example()
    _other_person_export(tmp_path / "other.obj", EXAMPLE / JAW)
    ref = _scaled_export(EXAMPLE / "captures" / "neutral.obj", 1000.0)
    m = export_difference(ref, _scaled_export(tmp_path / "other.obj", 1000.0), masks)
    assert m["still_median_mm"] > 2.0, m                     # 7.0-10.4 mm over three subjects
    why = identity_verdict(m, IdentityOptions())
    assert why and f"{m['still_median_mm']:.2f} mm" in why


def test_a_new_haircut_is_caught_though_hair_is_a_quarter_of_the_still_parts(tmp_path, masks):
    _need_example()
    shutil.copy(EXAMPLE / JAW, tmp_path / "jaw.obj")
    _new_haircut(tmp_path / "jaw.obj", 1000.0)
    ref = _scaled_export(EXAMPLE / "captures" / "neutral.obj", 1000.0)
    m = export_difference(ref, _scaled_export(tmp_path / "jaw.obj", 1000.0), masks)
    assert m["still_median_by_node_mm"]["Hair"] == pytest.approx(4.0, abs=0.2)
    assert m["still_median_by_node_mm"]["Face"] < 0.2
    assert identity_verdict(m, IdentityOptions()) is not None


# -- in the build: left out (warning, metrics), or refused with strict ------------------------

@pytest.fixture(scope="module")
def swapped(tmp_path_factory):
    """The example subject with its open_jaw capture replaced by another person's, and its
    fitted neutral (one fit for the tests below)."""
    _need_example()
    from pipeline.build_fit import fit_neutral
    from subject.manifest import read_manifest

    root = tmp_path_factory.mktemp("swap") / "example"
    shutil.copytree(EXAMPLE, root)
    _other_person_export(root / JAW, EXAMPLE / JAW)
    subject = read_manifest(root)
    return subject, fit_neutral(subject, lambda *_: None)


@pytest.mark.slow
def test_swapped_capture_is_left_out_with_a_warning_and_recorded(swapped):
    from adt_synthesis.personalize import personalized_adt

    subject, fit = swapped
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        adt, metrics = personalized_adt(subject, fit, log=lambda *_: None)
    ours = [w for w in seen if issubclass(w.category, CaptureIdentityWarning)]
    assert len(ours) == 1, [str(w.message) for w in seen]
    msg = str(ours[0].message)
    assert msg.startswith("capture open_jaw_1080.obj left out: its still parts") and " mm " in msg
    assert metrics["captures_left_out"] == ["open_jaw_1080.obj"]
    rec = metrics["captures"]["open_jaw_1080.obj"]
    assert rec["identity"]["still_median_mm"] > 2.0 and "left_out" in rec
    assert "3:open_jaw" not in metrics["tables_from_captures"]          # the generic table instead
    others = [v for k, v in metrics["captures"].items() if k != "open_jaw_1080.obj"]
    assert len(others) == 6 and all("left_out" not in v and v["identity"]["still_median_mm"] < 0.2 for v in others)
    # posed at the capture's amplitude the head opens its jaw, it does not become someone else
    from headmodel.adt_eval import compile_adt, fap_values

    posed = compile_adt(adt, fit.scene).apply(fit.scene, fap_values({"open_jaw": 1080}))
    for node in ("Face", "Hair"):
        d = np.linalg.norm(posed.world_points(node) - fit.scene.world_points(node), axis=1)
        assert np.median(d) < 2.0, (node, np.median(d))        # the sweep: 30 mm with the swap taken


@pytest.mark.slow
def test_strict_refuses_the_swapped_capture_naming_it(swapped):
    from adt_synthesis.personalize import personalized_adt

    subject, fit = swapped
    with pytest.raises(InputError) as e:
        personalized_adt(subject, fit, log=lambda *_: None, identity=IdentityOptions(strict=True))
    assert str(e.value).startswith(f"{subject.root / JAW}: not the neutral's person: its still parts")
    assert "--strict" in str(e.value)
