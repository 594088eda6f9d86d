"""Subject files stay inside the subject folder: a path or a symlink that leaves it is refused
with the manifest's line and the key, before any work."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from headmodel.errors import InputError
from subject.manifest import read_manifest

MANIFEST = """\
name = "alice"
units = "mm"
[neutral]
scan = "{scan}"
[[capture]]
file = "{capture}"
fap = "open_jaw"
value = 512
"""


def _subject(tmp_path: Path, scan: str = "scan/neutral.ply", capture: str = "captures/jaw.obj") -> Path:
    root = tmp_path / "subjects" / "alice"
    for f in ("scan/neutral.ply", "captures/jaw.obj"):
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_bytes(b"x")
    outside = tmp_path / "outside"
    outside.mkdir(exist_ok=True)
    (outside / "neutral.ply").write_bytes(b"x")
    (outside / "jaw.obj").write_bytes(b"x")
    (root / "subject.toml").write_text(MANIFEST.format(scan=scan, capture=capture))
    return root


def test_paths_inside_the_folder_read(tmp_path):
    s = read_manifest(_subject(tmp_path))
    assert s.neutral_scan.name == "neutral.ply" and s.captures[0].file.name == "jaw.obj"


def test_dotdot_out_of_the_folder_is_refused_naming_the_key(tmp_path):
    root = _subject(tmp_path, scan="../../outside/neutral.ply")
    with pytest.raises(InputError) as e:
        read_manifest(root)
    msg = str(e.value)
    assert msg.startswith(f"{root / 'subject.toml'}:4: scan = '../../outside/neutral.ply': leaves the subject folder")
    assert str(tmp_path / "outside" / "neutral.ply") in msg


def test_absolute_path_elsewhere_is_refused(tmp_path):
    target = tmp_path / "outside" / "jaw.obj"
    root = _subject(tmp_path, capture=str(target))
    with pytest.raises(InputError, match=r"subject\.toml:6: file = .*leaves the subject folder"):
        read_manifest(root)


def test_symlink_out_of_the_folder_is_refused(tmp_path):
    root = _subject(tmp_path, scan="scan/link.ply")
    os.symlink(tmp_path / "outside" / "neutral.ply", root / "scan" / "link.ply")
    with pytest.raises(InputError, match=r"subject\.toml:4: scan = 'scan/link.ply': leaves the subject "
                                         r"folder .* through a symlink"):
        read_manifest(root)


def test_symlinked_folder_out_of_the_subject_is_refused(tmp_path):
    root = _subject(tmp_path, capture="shared/jaw.obj")
    os.symlink(tmp_path / "outside", root / "shared")
    with pytest.raises(InputError, match=r"subject\.toml:6: file = 'shared/jaw.obj': leaves the subject folder"):
        read_manifest(root)


def test_symlink_that_stays_inside_is_fine(tmp_path):
    root = _subject(tmp_path, scan="scan/link.ply")
    os.symlink("neutral.ply", root / "scan" / "link.ply")
    assert read_manifest(root).neutral_scan.name == "link.ply"


def test_the_command_line_ends_in_one_line_and_status_2(tmp_path):
    root = _subject(tmp_path, scan="../../outside/neutral.ply")
    p = subprocess.run([sys.executable, "-m", "pipeline", "build", str(root), "-o", str(tmp_path / "model")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "leaves the subject folder" in lines[0] and "scan = " in lines[0], p.stderr
    assert not (tmp_path / "model").exists()
