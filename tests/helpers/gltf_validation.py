"""The Khronos glTF validator (npm gltf-validator, run through node) as a function of a path.

The validator lives in ``.node/`` (``make node-tools``, a prerequisite of ``make test``); when
it is missing it is installed there with npm; only a machine without node or npm skips, saying
why.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NODE_DIR = ROOT / ".node"
VALIDATOR = NODE_DIR / "node_modules" / "gltf-validator"
PACKAGE = "gltf-validator@2.0.0-dev.3.10"


def gltf_validator():
    """A function path -> the validator's JSON report (dict), or pytest.skip without node."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: cannot run the Khronos glTF validator")
    if not VALIDATOR.exists():
        npm = shutil.which("npm")
        if npm is None:
            pytest.skip("npm is not installed and .node/ has no gltf-validator (make node-tools)")
        p = subprocess.run([npm, "install", "-s", "--no-audit", "--no-fund", "--prefix", str(NODE_DIR), PACKAGE],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, f"npm install {PACKAGE} failed: {p.stderr[-500:]}"

    def run(path: Path) -> dict:
        p = subprocess.run([node, str(ROOT / "tools" / "gltf_validate.js"), str(path)],
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        return json.loads(p.stdout)

    return run


def issues_text(report: dict) -> str:
    """The first ten issues of a report, for an assertion message."""
    return "; ".join(f"{m['code']} at {m.get('pointer')}" for m in report["issues"]["messages"][:10])
