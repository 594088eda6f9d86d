"""fitting.scan.frame: any up axis, facing and unit found from the head; the head cut; inspect.

Thresholds: over the conventions corpus (docs/scan_conventions.md, 60 synthetic and ICT
scans) the found rotation was within 8 degrees of the truth; 15 leaves margin.
"""

from pathlib import Path

import numpy as np
import pytest

from helpers.corpora import corpus_file
from helpers.fit_subjects import generic, subject
from fitting.scan.cleaning import ScanCloud, load_scan
from fitting.scan.frame import upright_scan



def _angle(R1, R2):
    return np.degrees(np.arccos(np.clip((np.trace(R1.T @ R2) - 1) / 2, -1, 1)))


@pytest.mark.parametrize("frame, unit, k", [
    (np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), "m", 1000.0),     # face along +x, y up
    (np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]]), "cm", 10.0),      # z up, face along -y
    (np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1.0]]), "in", 25.4),     # upside down
])
def test_frame_and_unit_are_found_in_any_convention(frame, unit, k):
    scene, fps, _ = generic()
    _, _, _, P, pose, _ = subject(n_points=30000)
    scan = ScanCloud(P @ frame.T / k, None, None, None, None, 1.0, "auto")
    up = upright_scan(scan, scene, fps)
    assert up.orientation.unit == unit
    assert _angle(up.orientation.rotation, frame @ pose[:3, :3]) < 15.0
    assert up.orientation.margin > 0.05          # corpus: margins 0.1-0.3 on synthetic heads
    # the upright scan is in mm, the nose (most forward) near the generic's
    nose = up.scan.points[np.argmax(up.scan.points[:, 2])]
    assert abs(nose[1] - (-6.6)) < 25.0


def test_shoulders_are_cut_and_the_bust_is_found():
    lee = corpus_file("real-scans", "lee_perry_smith_head.obj")
    scene, fps, _ = generic()
    with pytest.warns(UserWarning):
        scan = load_scan(lee, "auto")
    up = upright_scan(scan, scene, fps)
    o = up.orientation
    assert o.unit == "m" and o.frame.startswith("up +y, face +z")
    assert 0.6 < up.head_kept < 0.98                  # the shoulders go, the head stays
    assert up.scan.points[:, 1].min() > -200.0


def test_inspect_command_writes_the_picture(tmp_path):
    import json

    from typer.testing import CliRunner

    import open3d as o3d

    from pipeline.cli import app

    _, _, _, P, _, _ = subject(n_points=20000)
    f = tmp_path / "scan.ply"
    # z up, face along +x, metres (model x, y, z -> file y, z, x)
    o3d.io.write_point_cloud(str(f), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P[:, [2, 0, 1]] / 1000.0)))
    out = tmp_path / "inspect.png"
    r = CliRunner().invoke(app, ["inspect", str(f), "-o", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout[r.stdout.index("{"):])
    assert out.stat().st_size > 10000 and summary["unit"] == "m" and summary["frame"].startswith("up +z, face +x")
