"""A test module's own case builders, for the bench scripts that re-run a test's measurement.

Test folders are not packages, and their names (tests/fitting/...) would shadow the
project's own packages, so a test module is loaded from its file under a private name.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
for _p in (TESTS, ROOT / "bench"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))


def test_module(rel: str):
    """The module tests/REL, loaded from its file."""
    spec = importlib.util.spec_from_file_location("_t_" + Path(rel).stem, TESTS / rel)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
