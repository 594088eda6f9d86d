#!/usr/bin/env python3
"""The photo fit of synthetic seeds under each emulated CPU kernel set (tools/cpu_kernels.py).

    bench/photo_kernel_spread.py 8 [6 1 ...] [--jpeg 90] [--fixed-paint]

prints, per seed and kernel set, the labels-right share per view, the face fit-to-truth
median and p95 and the feature-point median: the spread docs/thresholds.md gives for the
photo tests' bounds.  Each fit runs in a child process with that kernel set's environment.
``--jpeg Q`` fits the photos as the subject's writer stores them in JPEG (the JPEG test, seed 4);
``--fixed-paint`` finds the paint by the fixed colour test alone (``detect_grid(learn=False)``,
the outline test, seed 6).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from cpu_kernels import KERNELS  # noqa: E402

_CHILD = r'''
import functools, json, sys, tempfile
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from helpers.photo_truth import fit_synthetic_photos, shape_errors
if sys.argv[4] == "fixed":
    import fitting.photo.fit_steps as fit_steps  # where the fit looks detect_grid up
    fit_steps.detect_grid = functools.partial(fit_steps.detect_grid, learn=False)
with tempfile.TemporaryDirectory() as d:
    q = int(sys.argv[3]) or None
    subject, scene, fps, truth, imgs, res, acc = fit_synthetic_photos(Path(d), int(sys.argv[1]), jpeg_quality=q)
    e = shape_errors(res, truth, subject / "truth")
print(json.dumps({"labels_right": acc, "face_median_mm": e["face_fit_to_truth_mm_median"],
                  "face_p95_mm": e["face_fit_to_truth_mm_p95"], "feature_points_mm": e["feature_point_error_mm_median"]}))
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="*", type=int, default=[8])
    ap.add_argument("--jpeg", type=int, default=0, help="JPEG quality (0: the PNG photos)")
    ap.add_argument("--fixed-paint", action="store_true")
    a = ap.parse_args(argv)
    seeds = a.seeds
    tests = Path(__file__).resolve().parents[1] / "tests"
    test_dir = tests  # helpers.photo_truth is imported from the tests folder
    for seed in seeds:
        for name, extra in KERNELS.items():
            r = subprocess.run([sys.executable, "-c", _CHILD, str(seed), str(test_dir), str(a.jpeg),
                                "fixed" if a.fixed_paint else "learned"], env=dict(os.environ, **extra),
                               capture_output=True, text=True)
            lines = (r.stdout or r.stderr).strip().splitlines()
            print(seed, name, json.loads(lines[-1]) if r.returncode == 0 else f"failed: {lines[-1] if lines else r.returncode}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
