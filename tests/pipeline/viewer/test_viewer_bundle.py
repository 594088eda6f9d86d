"""The committed page script is the bundle of the committed sources (``make viewer-bundle``)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from pipeline.viewer import THREE_VERSION

ROOT = Path(__file__).resolve().parents[3]
NODE = ROOT / ".node" / "node_modules"
VIEWER = ROOT / "pipeline" / "viewer"


def test_bundle_is_built_from_the_sources(tmp_path):
    esbuild = NODE / ".bin" / "esbuild"
    if not esbuild.exists() or not (NODE / "three").is_dir():
        pytest.skip("esbuild and three are not in .node (make node-tools, run by make test, installs them from npm)")
    out = tmp_path / "bundle.js"
    make = (ROOT / "Makefile").read_text()
    flags = re.search(r"esbuild pipeline/viewer/src/main.js --bundle \\\n\s*(.+?) \\\n\s*--outfile", make).group(1)
    subprocess.run([str(esbuild), str(VIEWER / "src" / "main.js"), "--bundle", *flags.split(),
                    f"--outfile={out}"], check=True, cwd=ROOT, env={**os.environ, "NODE_PATH": str(NODE)})
    assert out.read_bytes() == (VIEWER / "static" / "headforge-viewer.js").read_bytes(), \
        "pipeline/viewer/static/headforge-viewer.js is stale: run `make viewer-bundle` and commit it"


def test_pinned_three_version_is_the_bundled_one():
    make = (ROOT / "Makefile").read_text()
    assert f"three@{THREE_VERSION}" in make
    bundle = (VIEWER / "static" / "headforge-viewer.js").read_text()
    assert f'"{THREE_VERSION.split(".")[1]}"' in bundle             # three's REVISION constant
    assert "The MIT License" in (VIEWER / "static" / "THREE_LICENSE").read_text()
