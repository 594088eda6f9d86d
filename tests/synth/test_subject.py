"""A whole synthetic subject: deterministic bytes, captures equal to the truth, readable manifest."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from headmodel.errors import InputError
from subject.manifest import read_manifest
from synth.photos import PhotoSettings
from synth.scanner import ScannerSettings
from synth.subject import SynthSettings, make_subject

SMALL = SynthSettings(scanner=ScannerSettings(angular_step_deg=2.0, vertical_step_mm=3.0),
                      capture_scanner=ScannerSettings(kind="structured_light", image_size=(96, 96), normals="none"),
                      photos=PhotoSettings(size=(480, 360)), keys=("open_jaw", "raise_l_i_eyebrow", "expression:joy"),
                      negative_keys=("raise_l_i_eyebrow",), dense=4, landmarks=True)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    a, _ = make_subject(out / "a", "s", 3, SMALL)
    b, _ = make_subject(out / "b", "s", 3, SMALL)
    return a, b


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes(made):
    a, b = made
    fa, fb = _files(a), _files(b)
    assert fa.keys() == fb.keys()
    differ = [k for k in fa if fa[k] != fb[k] and not k.endswith("scan_truth.npz")]
    assert not differ
    for k in fa:
        if k.endswith(".npz"):
            za, zb = np.load(a / k), np.load(b / k)
            assert za.files == zb.files and all(np.array_equal(za[f], zb[f]) for f in za.files)


def test_layout_and_manifest(made):
    a, _ = made
    for f in ("subject.toml", "scan/neutral.ply", "scan/landmarks.json", "photos/front.png", "photos/side.png",
              "photos/cameras.json", "truth/neutral.wrl", "truth/feature_points.json", "truth/scan_pose.json",
              "truth/cameras.json", "truth/grid.npz", "truth/captures.json", "truth/expressions.npz",
              "truth/subject.json"):
        assert (a / f).is_file(), f
    s = read_manifest(a)
    assert s.neutral_scan == a / "scan/neutral.ply"
    names = {(c.kind, c.name, c.value) for c in s.captures}
    assert ("fap", "open_jaw", 1080.0) in names and ("fap", "raise_l_i_eyebrow", -150.0) in names
    assert ("expression", "joy", 63.0) in names
    assert "K" in json.loads((a / "photos/cameras.json").read_text())["cameras"]["front"]
    assert "R" not in json.loads((a / "photos/cameras.json").read_text())["cameras"]["front"]


def test_captures_are_the_truth_at_their_amplitudes(made):
    from headmodel.formats import read_scene
    from subject.manifest import UNIT_MM
    from synth.truth import read_truth

    a, _ = made
    unit = read_manifest(a).unit_mm
    truth = read_truth(a / "truth")
    caps = json.loads((a / "truth/captures.json").read_text())["captures"]
    z = np.load(a / "truth/expressions.npz")
    assert len(caps) == 3 + 4 + 3
    for c in caps:
        key = c["key"].replace(":", "_")
        amps = z[f"{key}/amplitudes"]
        assert amps[c["amplitude_index"]] == c["value"] and 0.0 in amps and len(amps) >= 5
        for fmt in ("export", "export_wrl"):
            sc = read_scene(a / c[fmt])
            for mesh in ("Face",):
                want = truth.scene.world_points(mesh).copy()
                if f"{key}/{mesh}/vertices" in z.files:
                    v = z[f"{key}/{mesh}/vertices"]
                    want[v] += z[f"{key}/{mesh}/displacement"][c["amplitude_index"]]
                got = sc.world_points(mesh) * unit
                np.testing.assert_allclose(got, want, atol=1e-6)
        assert (a / c["scan"]).is_file()
    assert UNIT_MM[truth_unit(a)] == unit


def truth_unit(a: Path) -> str:
    return json.loads((a / "truth/scan_pose.json").read_text())["unit"]


def test_cli_batch_keeps_going_when_one_fails(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    import synth.subject as subj
    from pipeline.cli import app

    real = subj.make_subject

    def flaky(out, name, seed, settings=None, **kw):
        if seed == 8:
            raise RuntimeError("boom")
        return real(out, name, seed, replace(SMALL, photos=None, capture_scanner=None,
                                             keys=("open_jaw",)), **kw)

    monkeypatch.setattr(subj, "make_subject", flaky)
    r = CliRunner().invoke(app, ["synth", "-n", "3", "--seed", "7", "-o", str(tmp_path)])
    assert r.exit_code == 1
    assert "synth_0008" in r.output and "boom" in r.output
    assert (tmp_path / "synth_0007" / "subject.toml").is_file()
    assert (tmp_path / "synth_0009" / "subject.toml").is_file()
    assert not (tmp_path / "synth_0008").exists() and not (tmp_path / "synth_0008.tmp").exists()


def test_cli_refuses_bad_options(tmp_path):
    from typer.testing import CliRunner

    from pipeline.cli import app

    r = CliRunner().invoke(app, ["synth", "-o", str(tmp_path), "--amplitudes", "0.5,2"])
    assert r.exit_code != 0
    r = CliRunner().invoke(app, ["synth", "-o", str(tmp_path), "--keys", "open_yaw"])
    assert r.exit_code != 0
    for bad in ("blue", "#12345", "#12345g"):
        r = CliRunner().invoke(app, ["synth", "-o", str(tmp_path), "--paint", bad])
        assert r.exit_code != 0 and "--paint must be a colour #RRGGBB" in str(r.exception), r.exception


def test_photo_options_reach_the_photo_settings():
    from pipeline.commands_synth import PhotoOptions, SynthOptions, settings_from_options

    def options(*photo):
        return SynthOptions("cylindrical", True, "1.0", None, "png", "photos", "export", False, False, None, *photo)

    s = settings_from_options(options(PhotoOptions(size="800x600", paint="#ff8000", clothing=True)))
    assert s.photos.size == (800, 600) and s.photos.clothing
    assert s.photos.paint_color == pytest.approx((1.0, 128 / 255, 0.0))
    plain = settings_from_options(options())
    assert not plain.photos.clothing and plain.photos.size == (2000, 1500) and not plain.photos.shadows
    lit = settings_from_options(options(PhotoOptions(shadows=True, light_radius_deg=3.0)))
    assert lit.photos.shadows and lit.photos.light_radius_deg == 3.0
    for bad in (PhotoOptions(light_radius_deg=3.0), PhotoOptions(shadows=True, light_radius_deg=45.0)):
        with pytest.raises(InputError, match="--light-radius-deg"):
            settings_from_options(options(bad))


def test_photo_subject_manifest_and_coloured_scan(tmp_path):
    from headmodel.formats import read_mesh

    s = replace(SMALL, neutral="photos", keys=("open_jaw",), negative_keys=(), capture_scanner=None, landmarks=False)
    path, times = make_subject(tmp_path, "p", 4, s)
    m = read_manifest(path)
    assert m.neutral_scan is None and m.neutral_photos.front.name == "front.png"
    assert m.board is not None and m.cameras == path / "photos/cameras.json"
    assert set(times) == {"identity", "scan", "photos", "captures", "truth"}
    scan = read_mesh(path / "scan/neutral.ply")
    assert scan.colors is not None and 0.3 < float(np.median(scan.colors[:, 0])) <= 1.0


def test_capture_scans_carry_colours_that_move_with_the_skin(made):
    """Every capture scan is coloured, and the colour at a point is the truth's colour at the
    *posed* skin there: on the opened jaw's chin and lower lip (moved >= 5 mm) a scan point
    matches the colour of its nearest posed Face vertex far better than that of its nearest
    neutral vertex (whose skin has left)."""
    from scipy.spatial import cKDTree

    from headmodel.formats import read_mesh
    from headmodel.makehuman.generic import load_generic
    from synth.stages import _vertex_colors
    from synth.truth import read_truth

    a, _ = made
    truth = read_truth(a / "truth")
    caps = json.loads((a / "truth/captures.json").read_text())["captures"]
    z = np.load(a / "truth/expressions.npz")
    for c in caps:
        assert read_mesh(a / c["scan"]).colors is not None, c["scan"]
    c = next(c for c in caps if c["key"] == "open_jaw" and c["value"] == 1080.0)
    scan = read_mesh(a / c["scan"])
    pose = np.asarray(c["scan_model_to_scan"])
    X = (scan.points - pose[:3, 3]) @ np.linalg.inv(pose[:3, :3]).T          # model mm
    first = 0
    for shape, _ in truth.scene.shapes():
        if shape.geometry is truth.scene.node("Face"):
            break
        first += shape.geometry.n_points
    V0 = truth.scene.world_points("Face")
    C = _vertex_colors(truth.scene, load_generic().base_dir)[first:first + len(V0)]
    D = np.zeros_like(V0)
    D[z["open_jaw/Face/vertices"]] = z["open_jaw/Face/displacement"][c["amplitude_index"]]
    V1 = V0 + D
    d1, j1 = cKDTree(V1).query(X)
    _, j0 = cKDTree(V0).query(X)
    moved = (d1 < 1.5) & (np.linalg.norm(D[j1], axis=1) > 5.0)
    assert moved.sum() > 50
    posed = np.linalg.norm(scan.colors[moved] - C[j1[moved]], axis=1)
    neutral = np.linalg.norm(scan.colors[moved] - C[j0[moved]], axis=1)
    assert np.median(posed) < 0.5 * np.median(neutral) + 1e-3
    assert np.mean(posed) < 0.5 * np.mean(neutral)
