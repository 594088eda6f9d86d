"""``headforge build`` / ``fit`` / ``batch`` end to end on the shipped example subject."""

import json
import shutil

import numpy as np
import pytest

from headmodel.errors import InputError
from headmodel.resources import package_data_dir

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from pipeline.build import build_subject

    out = tmp_path_factory.mktemp("build") / "model"
    metrics = build_subject(EXAMPLE, out, backend="numpy", log=lambda *_: None)
    return out, metrics


def test_model_directory_is_complete_and_consistent(built):
    from headmodel.adt_eval import compile_adt
    from headmodel.fdt import read_fdt
    from pipeline.model_dir import load_model

    out, metrics = built
    for f in ("example.wrl", "example.adt", "example.fdt.wrl", "metrics.json", "report.html",
              "fit_front.png", "fit_residual.png", "sheet.png"):
        assert (out / f).is_file(), f
    scene, adt, _, name = load_model(out)
    assert name == "example" and len(adt.tables) == 86       # 66 low-level, 14 visemes, 6 expressions
    own = set(metrics["synthesis"]["tables_from_captures"])
    assert {"3:open_jaw", "19:close_t_l_eyelid", "2:joy", "1:aa"} <= own
    assert len(own) + len(metrics["synthesis"]["tables_from_generic"]) == 86
    fdt_scene, fdt_adt = read_fdt(out / "example.fdt.wrl")
    assert fdt_adt == adt
    s2m = np.array(json.loads((out / "metrics.json").read_text())["scan_to_model"])
    assert s2m.shape == (4, 4)
    html = (out / "report.html").read_text()
    for img in __import__("re").findall(r"(?:src|href)='([^']+)'", html):
        assert (out / img).is_file(), img
    assert "<a href='sheet.png'>" in html
    import imageio.v3 as iio
    assert iio.imread(out / "sheet.png").shape[:2] == (29 * 160, 9 * 160)   # 86 tables, 3 a row
    compile_adt(adt, scene)


def test_captured_motion_is_reproduced_at_its_amplitude(built):
    """Same-topology exports: the table plays back the export's motion (relative to the
    neutral export it was made from) on the fitted neutral, mean error <= 0.01 mm."""
    from adt_synthesis.personalize import _scaled
    from adt_synthesis.registration import read_export
    from headmodel.adt_eval import compile_adt, fap_values
    from subject.manifest import read_manifest
    from pipeline.model_dir import load_model

    out, _ = built
    scene, adt, _, _ = load_model(out)
    compiled = compile_adt(adt, scene)
    subject = read_manifest(EXAMPLE / "subject.toml")
    unit = subject.unit_mm
    ref = _scaled(read_export(subject.neutral_export), unit).world_points("Face")
    for c in subject.captures:
        cap = _scaled(read_export(c.file), unit).world_points("Face")
        want = cap - ref
        key = c.name if c.fap in (1, 2) else c.fap
        posed = compiled.apply(scene, fap_values({key: c.value}))
        got = posed.world_points("Face") - scene.world_points("Face")
        moving = np.linalg.norm(want, axis=1) > 0.01
        err = np.linalg.norm(got - want, axis=1)[moving].mean()
        assert err <= 0.01, (c.file.name, err)


def test_fit_only_and_refusals(tmp_path):
    from pipeline.build import fit_subject

    m = fit_subject(EXAMPLE, tmp_path / "fit", backend="numpy", log=lambda *_: None)
    assert (tmp_path / "fit" / "example.wrl").is_file() and not (tmp_path / "fit" / "example.adt").exists()
    assert m["scan_to_fit_mm"]["median"] < 0.5
    with pytest.raises(InputError, match="subject.toml"):
        fit_subject(tmp_path, tmp_path / "nothing", log=lambda *_: None)
    assert not (tmp_path / "nothing").exists()


def test_batch_finishes_the_others_and_reports_the_broken_one(tmp_path):
    from pipeline.batch import run_batch

    root = tmp_path / "subjects"
    shutil.copytree(EXAMPLE, root / "good", ignore=shutil.ignore_patterns("captures", "photos"))
    shutil.copytree(root / "good", root / "broken")
    for d in ("good", "broken"):
        text = (root / d / "subject.toml").read_text()
        (root / d / "subject.toml").write_text(text.split("[[capture]]")[0].replace('export = "captures/neutral.obj"\n', ""))
    (root / "broken" / "scan" / "neutral.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
    rows = run_batch(root, tmp_path / "out", mode="fit", workers=2, log=lambda *_: None)
    by = {r["subject"]: r for r in rows}
    assert by["good"]["ok"] and (tmp_path / "out" / "good" / "example.wrl").is_file()
    assert not by["broken"]["ok"] and "neutral.ply" in by["broken"]["error"]
    assert by["good"]["face_fit_to_truth_median_mm"] is not None
    assert json.loads((tmp_path / "out" / "summary.json").read_text())[0]["subject"] == "broken"
