"""`headforge grid-guide`: a real PDF with the how-to page and three life-size views; bad
output paths refused in one line, exit 2, nothing written."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
A3_PT = (297.0 / 25.4 * 72.0, 420.0 / 25.4 * 72.0)


def headforge(*args, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pipeline", *args], capture_output=True, text=True,
                          env=env, cwd=cwd)


@pytest.fixture(scope="module")
def guide(tmp_path_factory):
    out = tmp_path_factory.mktemp("guide") / "guide.pdf"
    p = headforge("grid-guide", "-o", str(out))
    assert p.returncode == 0, p.stderr
    return out, p


def test_guide_is_a_pdf_with_the_pages(guide):
    out, p = guide
    data = out.read_bytes()
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    pages = re.findall(rb"/Type\s*/Page\b(?!s)", data)
    assert len(pages) == 4                       # how-to, front, side, three-quarter
    boxes = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", data)
    assert len(boxes) == 4
    for w, h in boxes:
        assert abs(float(w) - A3_PT[0]) < 0.5 and abs(float(h) - A3_PT[1]) < 0.5
    assert "4 pages" in p.stdout
    assert [q.name for q in out.parent.iterdir()] == ["guide.pdf"]     # no temporaries left


def test_front_view_is_life_size():
    """Millimetres on the page are millimetres on the head: 50 mm steps in the plane through the
    head's centre land 50 mm apart, and the grid is as wide as the head's, ear to ear (drawn
    in perspective from 10 m: within 2 %)."""
    from pipeline.commands_guide import view_drawing
    from headmodel.generic import generic_dir, load_generic_head
    from headmodel.grid import generic_grid

    scene, fps = load_generic_head()
    grid = generic_grid(scene.node("Face"), fps)
    pts = np.concatenate([(m[:3, :3] @ s.geometry.points.T + m[:3, 3:]).T for s, m in scene.shapes()])
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    steps = centre + np.array([[0, 0, 0], [50, 0, 0], [0, 50, 0], [-50, -50, 0]], float)
    _, extent, segs, marks = view_drawing(scene, grid, "front", marks=steps, base_dir=generic_dir())
    np.testing.assert_allclose(marks, [[0, 0], [50, 0], [0, 50], [-50, -50]], atol=0.02 * 50)
    W = scene.world_points("Face")[np.unique(grid)]
    width = np.ptp(W[:, 0])
    assert abs(np.ptp(segs.reshape(-1, 2)[:, 0]) - width) < 0.02 * width
    assert len(segs) > 1000 and extent[1] - extent[0] > width


@pytest.mark.parametrize("case", ["folder", "suffix", "under_a_file"])
def test_bad_output_is_one_line_exit_2(tmp_path, case):
    (tmp_path / "a_file").write_text("x")
    out = {"folder": tmp_path, "suffix": tmp_path / "guide.png",
           "under_a_file": tmp_path / "a_file" / "guide.pdf"}[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    p = headforge("grid-guide", "-o", str(out))
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("headforge: error: "), p.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before
