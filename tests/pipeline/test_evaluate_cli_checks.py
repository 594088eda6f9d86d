"""`headforge evaluate`: output checked before the work, the scan-placement numbers read
without the model-frame convention, and a warning for another subject's truth."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from headmodel.errors import InputError
from pipeline.evaluate import evaluate
from helpers.evaluate_cases import FPS, MASK, TRUTH_FACE, small_head, write_model_dir, write_truth_dir


def invoke(args):
    from pipeline.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.parametrize("case", ["proc", "folder", "heatmap_folder"])
def test_output_is_checked_before_the_work(tmp_path, case, monkeypatch):
    gt = write_truth_dir(tmp_path)
    out = write_model_dir(tmp_path, small_head())
    report = {"proc": Path("/proc/ev.json"), "folder": tmp_path / "ev.json",
              "heatmap_folder": tmp_path / "r.json"}[case]
    if case == "folder":
        report.mkdir()
    if case == "heatmap_folder":
        (tmp_path / "r_heatmap.png").mkdir()
    worked = []
    monkeypatch.setattr("pipeline.evaluate.evaluate", lambda *a, **k: worked.append(1))
    r = invoke(["evaluate", out, "--truth", gt, "-o", report])
    assert isinstance(r.exception, InputError), (r.output, r.exception)
    assert not worked


def test_unwritable_report_is_one_line_and_exit_2(tmp_path):
    gt = write_truth_dir(tmp_path)
    out = write_model_dir(tmp_path, small_head())
    headforge = Path(sys.executable).parent / "headforge"
    p = subprocess.run([str(headforge), "evaluate", str(out), "--truth", str(gt), "-o", "/proc/ev.json"],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and p.stderr.startswith("headforge: error: /proc/ev.json")


def _scanned_truth(tmp_path, truth_scene=None, name="subject"):
    from synth.scan_output import write_scan
    from synth.scanner import ScannerSettings, scan
    from synth.truth import head_arrays, write_truth

    truth = truth_scene or small_head()
    V, F, labels = head_arrays(truth)
    s = ScannerSettings(angular_step_deg=2.0, vertical_step_mm=4.0, unit="cm", normals="none", outlier_fraction=0.0)
    res = scan(V, F, s, seed=3, labels=labels)
    subject = tmp_path / name
    write_scan(res, subject / "scan" / "neutral.ply")
    gt = write_truth(subject / "truth", truth, feature_points=FPS, face_mask=MASK, scan=res,
                     scan_file="scan/neutral.ply", settings=s, seed=3)
    return gt, res


def test_a_model_frame_offset_is_not_a_scan_placement_error(tmp_path):
    """A perfect fit written in a frame 20 mm off the truth's (what the fit's convention does
    to a face that sits off the generic's place): its scan_to_model carries the same 20 mm."""
    gt, res = _scanned_truth(tmp_path)
    shift = np.eye(4)
    shift[:3, 3] = [-12.0, 16.0, 0.0]                     # truth frame -> the fit's frame
    fitted = small_head(TRUTH_FACE + shift[:3, 3])
    out = write_model_dir(tmp_path, fitted, scan_to_model=shift @ np.linalg.inv(res.pose))
    r = evaluate(out, gt)
    assert r["scan_to_model_error_mm"]["median"] == pytest.approx(20.0)      # the raw number
    assert r["scan_placement_error_mm"]["max"] < 1e-6
    assert r["model_frame_offset_mm"]["median"] == pytest.approx(20.0)
    # a registration that is really off still shows, frames matched or not
    off = shift @ np.linalg.inv(res.pose)
    off[:3, 3] += [3.0, 0.0, 0.0]
    bad = evaluate(write_model_dir(tmp_path, fitted, "off", scan_to_model=off), gt)
    assert bad["scan_placement_error_mm"]["median"] == pytest.approx(3.0)
    cli = invoke(["evaluate", out, "--truth", gt, "--no-heatmap", "--backend", "numpy"])
    assert cli.exit_code == 0, (cli.output, cli.exception)
    lines = {line.split(":")[0].strip(): line for line in cli.output.splitlines()}
    assert "scan_to_model" not in lines                    # no raw key as a label
    assert "median 0.000 mm" in lines["scan placement"] and "true pose" in lines["scan placement"]
    assert "median 20.000 mm" in lines["model frame offset"] and "not an error" in lines["model frame offset"]


def _warnings(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("headforge: warning:")]


def test_another_subjects_truth_is_warned_about(tmp_path):
    gt, res = _scanned_truth(tmp_path, name="bob")
    (gt.parent / "subject.toml").write_text('name = "bob"\nunits = "cm"\n')
    out = write_model_dir(tmp_path, small_head(), "alice", scan_to_model=np.linalg.inv(res.pose))
    metrics = json.loads((out / "metrics.json").read_text())
    (out / "metrics.json").write_text(json.dumps({**metrics, "subject": "alice"}))
    r = invoke(["evaluate", out, "--truth", gt, "--no-heatmap"])
    assert r.exit_code == 0, (r.output, r.exception)
    (warning,) = _warnings(r.output)
    assert "another subject" in warning and "'alice'" in warning and "'bob'" in warning
    (gt.parent / "subject.toml").write_text('name = "alice"\nunits = "cm"\n')
    r = invoke(["evaluate", out, "--truth", gt, "--no-heatmap"])
    assert r.exit_code == 0 and not _warnings(r.output), r.output


def test_a_face_centimetres_from_the_truth_is_warned_about(tmp_path):
    gt = write_truth_dir(tmp_path)
    other = small_head(TRUTH_FACE * [1.3, 0.75, 1.3])         # no names to compare: the distance says it
    r = evaluate(write_model_dir(tmp_path, other), gt)
    assert r["face_fit_to_truth_mm"]["median"] > 5 and "another subject" in r["warnings"][0]
    assert "warnings" not in evaluate(write_model_dir(tmp_path, small_head(), "same"), gt)
