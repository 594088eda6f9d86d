"""`headforge evaluate`: zero against itself, known offsets, face region, scan metrics, CLI,
and the truth layout (write_truth / read_truth / head_arrays)."""

import json

import numpy as np
import pytest

from headmodel.errors import InputError
from headmodel.geometry import vertex_normals
from pipeline.evaluate import evaluate, write_report
from synth.truth import head_arrays, read_truth, write_truth
from helpers.evaluate_cases import FPS, MASK, TRUTH_FACE, small_head, write_model_dir, write_truth_dir


def test_truth_against_itself_is_zero(tmp_path):
    gt = write_truth_dir(tmp_path)
    r = evaluate(write_model_dir(tmp_path, small_head()), gt)
    assert r["topology_shared"] and r["face_region"] == "truth face_mask.npy"
    assert r["face_region_vertices"] == MASK.sum()
    for key in ("face_vertex_error_mm", "all_face_vertex_error_mm", "face_fit_to_truth_mm",
                "face_truth_to_fit_mm", "feature_point_error_stats_mm"):
        assert r[key]["max"] < 1e-9, key
    assert r["face_normal_deviation_deg"]["max"] < 1e-4
    assert r["face_vertex_under_1mm_share"] == 1.0
    assert set(r["feature_point_error_mm"]) == set(FPS)


@pytest.mark.parametrize("offset", [0.5, 1.5])
def test_known_normal_offset(tmp_path, offset):
    gt = write_truth_dir(tmp_path)
    truth = small_head()
    V, F = TRUTH_FACE, truth.node("Face").triangles()
    moved = V + offset * vertex_normals(V, F)
    r = evaluate(write_model_dir(tmp_path, small_head(moved)), gt, alignment="none")
    assert r["face_vertex_error_mm"]["median"] == pytest.approx(offset, abs=1e-9)
    assert r["face_vertex_error_mm"]["max"] == pytest.approx(offset, abs=1e-9)
    assert r["face_fit_to_truth_mm"]["median"] == pytest.approx(offset, rel=0.03)
    assert r["face_truth_to_fit_mm"]["median"] == pytest.approx(offset, rel=0.03)
    assert r["face_vertex_under_1mm_share"] == (1.0 if offset < 1 else 0.0)
    assert r["feature_point_error_mm"]["9.3"] == pytest.approx(offset, abs=1e-9)
    assert r["feature_point_error_mm"]["11.1"] == pytest.approx(0.0, abs=1e-9)   # the hair did not move
    assert r["face_normal_deviation_deg"]["median"] < 1.0        # an offset surface keeps its normals


def test_known_translation_and_region(tmp_path):
    gt = write_truth_dir(tmp_path)
    shifted = TRUTH_FACE + np.where(MASK[:, None], 0.0, [0.0, 0.0, 3.0])  # only outside the region
    r = evaluate(write_model_dir(tmp_path, small_head(shifted)), gt, alignment="none")
    assert r["face_vertex_error_mm"]["max"] == 0.0
    assert r["all_face_vertex_error_mm"]["max"] == pytest.approx(3.0)
    everywhere = evaluate(write_model_dir(tmp_path, small_head(TRUTH_FACE + [2.0, 0.0, 0.0]), "b"), gt, alignment="none")
    assert everywhere["face_vertex_error_mm"]["mean"] == pytest.approx(2.0)
    assert everywhere["feature_point_error_mm"]["2.1"] == pytest.approx(2.0)


def test_other_topology_gives_surface_metrics_only(tmp_path):
    gt = write_truth_dir(tmp_path)
    fine = small_head(resolution=40)
    r = evaluate(write_model_dir(tmp_path, fine), gt)
    assert not r["topology_shared"] and "face_vertex_error_mm" not in r
    assert r["face_region"] != "truth face_mask.npy"
    # a finer tessellation of the same ellipsoid: its vertices lie inside the coarse one's chords
    assert 0.0 < r["face_fit_to_truth_mm"]["max"] < 3.0
    assert "feature_point_error_mm" not in r or "9.3" not in r["feature_point_error_mm"]


def test_scan_metrics(tmp_path):
    from synth.scan_output import write_scan
    from synth.scanner import ScannerSettings, scan

    truth = small_head()
    V, F, labels = head_arrays(truth)
    s = ScannerSettings(angular_step_deg=1.0, vertical_step_mm=2.0, unit="cm", normals="none", outlier_fraction=0.01)
    res = scan(V, F, s, seed=3, labels=labels)
    subject = tmp_path / "subject"
    write_scan(res, subject / "scan" / "neutral.ply")
    gt = write_truth(subject / "truth", truth, feature_points=FPS, face_mask=MASK, scan=res,
                     scan_file="scan/neutral.ply", settings=s, seed=3)
    t = read_truth(gt)
    assert np.allclose(t.scan_pose, res.pose) and t.scan_path == (subject / "scan" / "neutral.ply").resolve()
    assert np.array_equal(t.scan_outlier, res.is_outlier)
    good = evaluate(write_model_dir(tmp_path, small_head(), scan_to_model=np.linalg.inv(res.pose)), gt)
    assert good["scan_to_model_error_mm"]["max"] < 1e-9
    assert good["scan_to_truth_mm"]["median"] < 0.3 and good["scan_to_fit_mm"]["median"] < 0.3
    assert good["scan_inliers_to_fit_mm"]["max"] < 1.5 < good["scan_to_fit_mm"]["max"]
    assert good["scan_to_fit_mm"]["n"] == len(res.points)
    off = np.linalg.inv(res.pose)
    off[:3, 3] += [3.0, 0.0, 0.0]                  # a registration 3 mm off along x
    bad = evaluate(write_model_dir(tmp_path, small_head(), "off", scan_to_model=off), gt)
    assert bad["scan_to_model_error_mm"]["median"] == pytest.approx(3.0)
    assert bad["scan_to_fit_mm"]["median"] > good["scan_to_fit_mm"]["median"] + 0.5


def test_report_json_and_heatmap(tmp_path):
    gt = write_truth_dir(tmp_path)
    V, F = TRUTH_FACE, small_head().node("Face").triangles()
    out = write_model_dir(tmp_path, small_head(V + 0.5 * vertex_normals(V, F)))
    png = tmp_path / "heat.png"
    r = evaluate(out, gt, heatmap=png, backend="numpy", alignment="none")
    write_report(r, tmp_path / "r.json")
    back = json.loads((tmp_path / "r.json").read_text())
    assert back["face_vertex_error_mm"]["median"] == pytest.approx(0.5)
    import imageio.v3 as iio

    img = iio.imread(png)
    assert img.ndim == 3 and img.shape[1] > 2 * 384 and len(np.unique(img.reshape(-1, img.shape[2]), axis=0)) > 20


def test_cli_evaluate(tmp_path):
    from typer.testing import CliRunner

    from pipeline.cli import app

    gt = write_truth_dir(tmp_path)
    out = write_model_dir(tmp_path, small_head())
    res = CliRunner().invoke(app, ["evaluate", str(out), "--truth", str(gt), "--backend", "numpy"])
    assert res.exit_code == 0, res.output
    report = json.loads((out / "evaluation.json").read_text())
    assert report["face_vertex_error_mm"]["max"] == pytest.approx(0.0, abs=1e-9)
    assert (out / "evaluation_heatmap.png").is_file() and "Face per-vertex error" in res.output
    res = CliRunner().invoke(app, ["evaluate", str(out), "--truth", str(tmp_path / "nowhere"), "--no-heatmap"])
    assert isinstance(res.exception, InputError) and "not a truth folder" in str(res.exception)


def test_bad_truth_files_are_input_errors(tmp_path):
    gt = write_truth_dir(tmp_path)
    out = write_model_dir(tmp_path, small_head())
    (gt / "face_mask.npy").unlink()
    np.save(gt / "face_mask.npy", np.ones(3, bool))
    with pytest.raises(InputError, match="face_mask.npy"):
        evaluate(out, gt)
    (gt / "face_mask.npy").unlink()
    (gt / "scan_pose.json").write_text('{"model_to_scan": [[1, 0], [0, 1]]}')
    with pytest.raises(InputError, match="model_to_scan"):
        evaluate(out, gt)
    (gt / "scan_pose.json").unlink()
    (gt / "feature_points.json").write_text('{"positions": {"9.3": [1, 2]}}')
    with pytest.raises(InputError, match="9.3"):
        evaluate(out, gt)
    (gt / "feature_points.json").unlink()
    (out / "metrics.json").write_text("{not json")
    with pytest.raises(InputError, match="metrics.json"):
        evaluate(out, write_truth_dir(tmp_path / "again", scan=None))
    (gt / "neutral.wrl").unlink()
    with pytest.raises(InputError, match="neutral.wrl"):
        evaluate(out, gt)


def test_head_arrays_labels_and_world_coordinates():
    scene = small_head()
    V, F, labels = head_arrays(scene, None)
    n_face = len(scene.node("Face").triangles())
    assert (labels[:n_face] == "skin").all() and (labels[n_face:] == "hair").all()
    assert np.allclose(V[: len(TRUTH_FACE)], TRUTH_FACE + [0, 5.0, 0])
    assert F.max() == len(V) - 1


def test_head_arrays_labels_face_regions():
    scene = small_head()
    face_tri = scene.node("Face").triangles()
    ears = np.abs(TRUTH_FACE[:, 0]) > 70.0
    interior = TRUTH_FACE[:, 2] > 85.0
    _, _, labels = head_arrays(scene, {"ears": ears, "interior": interior})
    lab = labels[: len(face_tri)]
    assert (lab[ears[face_tri].all(axis=1)] == "ear").all() and (lab == "ear").any()
    assert (lab[interior[face_tri].all(axis=1)] == "mouth").all() and (lab == "mouth").any()
    assert (lab[~(ears | interior)[face_tri].any(axis=1)] == "skin").all()
    _, _, plain = head_arrays(scene, None)
    assert set(plain[: len(face_tri)]) == {"skin"}


def test_rigid_alignment_removes_a_difference_of_model_frames(tmp_path):
    """A fit that is right up to where its frame puts the face (3 deg, 5 mm) scores ~0 after
    the default rigid alignment and millimetres without it."""
    from scipy.spatial.transform import Rotation

    gt = write_truth_dir(tmp_path)
    R = Rotation.from_euler("xyz", [3.0, -2.0, 1.0], degrees=True).as_matrix()
    moved = TRUTH_FACE @ R.T + [5.0, -2.0, 1.0]
    out = write_model_dir(tmp_path, small_head(moved), "moved")
    aligned = evaluate(out, gt)
    raw = evaluate(out, gt, alignment="none")
    assert aligned["alignment"]["kind"] == "rigid" and aligned["alignment"]["translation_mm"] > 4
    assert aligned["face_vertex_error_mm"]["max"] < 1e-6
    assert aligned["face_fit_to_truth_mm"]["max"] < 1e-6
    assert raw["face_vertex_error_mm"]["median"] > 3.0
