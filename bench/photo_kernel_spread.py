#!/usr/bin/env python3
"""The photo fit of synthetic seeds under each emulated CPU kernel set (tools/cpu_kernels.py).

    bench/photo_kernel_spread.py 8 [6 1 ...]

prints, per seed and kernel set, the labels-right share per view, the face fit-to-truth
median and p95 and the feature-point median: the spread docs/thresholds.md gives for the
photo tests' bounds.  Each fit runs in a child process with that kernel set's environment.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from cpu_kernels import KERNELS  # noqa: E402

_CHILD = r'''
import json, sys, tempfile
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from helpers.photo_truth import fit_synthetic_photos, shape_errors
with tempfile.TemporaryDirectory() as d:
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(Path(d), int(sys.argv[1]))
    e = shape_errors(res, truth, subject / "truth")
print(json.dumps({"labels_right": acc, "face_median_mm": e["face_fit_to_truth_mm_median"],
                  "face_p95_mm": e["face_fit_to_truth_mm_p95"], "feature_points_mm": e["feature_point_error_mm_median"]}))
'''


def main(argv=None) -> int:
    seeds = [int(s) for s in (argv if argv is not None else sys.argv[1:])] or [8]
    tests = Path(__file__).resolve().parents[1] / "tests"
    test_dir = tests  # helpers.photo_truth is imported from the tests folder
    for seed in seeds:
        for name, extra in KERNELS.items():
            r = subprocess.run([sys.executable, "-c", _CHILD, str(seed), str(test_dir)], env=dict(os.environ, **extra),
                               capture_output=True, text=True)
            lines = (r.stdout or r.stderr).strip().splitlines()
            print(seed, name, json.loads(lines[-1]) if r.returncode == 0 else f"failed: {lines[-1] if lines else r.returncode}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
