#!/usr/bin/env python3
"""The spread over seeds of the figures that single-seed tests bound (issue 14's audit).

    PYTHONPATH=. .venv/bin/python bench/threshold_spread.py [--seeds 1-5] [CASE ...]

Each case is one test's own measurement (same recipe, same helpers, same figure) with its
random draw - the synthetic subject, the scan, the noise - taken from each seed in turn
instead of the one the test fixes.  It prints, per figure, the value for every seed and the
range; the tables linked from docs/thresholds.md set each bound outside that range and inside what the
failure the test guards would give.  Cases (the tests they mirror; a test's own seed is in
brackets):

- ``scan_cheek``: tests/fitting/scan/test_fit_scan.py, the cheek-hole cloud in metres
  [deformation 2, scan 3; seed s draws deformation s, scan s + 1];
- ``scan_top``: the same file, the scan without the top of the head [same];
- ``scan_mesh``: tests/fitting/scan/test_fit_scan_inputs.py, the range mesh in cm with
  landmarks [same];
- ``nricp_hole``, ``nricp_landmarks``, ``nricp_large``: tests/fitting/nonrigid/test_nricp.py,
  the target's sampling [0; seed s samples with s - 1];
- ``nricp_reverse``: tests/fitting/nonrigid/test_reverse_claims.py, the border-slack and the
  reverse-claims fits [0; s - 1];
- ``icp``: tests/fitting/test_rigid.py, the two ICP tests' clouds [0 and 3; seed s draws
  s - 1 and s + 2];
- ``triangulate``: tests/fitting/photo/test_triangulate.py, points and pixel noise [0; s - 1];
- ``cameras``: tests/fitting/photo/test_cameras.py, the rendered board's noise [0; s - 1];
- ``color_match``: tests/fitting/scan/test_color_match.py, the scan's samples and the
  garbage colours [0; s - 1];
- ``profile``: tests/fitting/scan/test_profile.py, the head-like surface's sampling jitter in
  the four poses, the rolled whole head, the missed rows, the stray points [0 (strays 3);
  s - 1 (strays s + 2)];
- ``profile_rest``: the same file's frontal plane, reference profile (and a reference
  marked 5 mm off, the failure) and the missed rows' curve depth [0; s - 1];
- ``stray_returns``: tests/fitting/scan/test_cleaning.py, the strays before a dome [1; s];
- ``clutter_bare``: tests/fitting/scan/test_clutter.py, the bare head's samples [4; s + 3];
- ``photo_fit``: tests/fitting/photo/test_fit_photos.py's cameras, front junctions and
  texture, synthetic person s made and fitted as its fixtures do [1; s]; ~16 CPU-s a seed;
- ``cameras_pair``: tests/fitting/photo/test_cameras.py's pair [1, 2; 2s - 1, 2s];
- ``synth_photos``: tests/synth/test_photos.py, the person and the photos [21, 22;
  19 + 2s, 20 + 2s], and the crossings read with the stated camera 1 px off (the failure);
- ``scan_metrics``: tests/pipeline/test_evaluate.py's scan [3; s + 2];
- ``scanner_normals``: tests/synth/test_scanner.py's estimated normals [0; s - 1];
- ``subject_colours``: tests/synth/test_subject.py's scan and capture colours [persons 4
  and 3; s + 3 and s + 2];
- ``speech_marks``: tests/pipeline/speech/test_speech_timing.py's mark [its sentence; seed
  s > 1 is CORPUS[s - 2] with a mark before each word but the first];
- ``prior``: tests/adt_synthesis/test_registration_prior.py, the scan's depth noise [1; s];
- ``prior_widen``: tests/adt_synthesis/test_prior_widen.py, the scan's depth noise [1; s];
- ``capture_rest``: tests/adt_synthesis/test_capture_rest.py, the random hinge [7; s + 5];
- ``color``: tests/adt_synthesis/test_registration_color.py, the skin samples and noise
  [0, 1, 2 for its three tests; s - 1 for all three];
- ``registration``: tests/adt_synthesis/test_registration_accuracy.py's small subject (five
  motions, one scan capture each) drawn as synthetic person s [5]; about 80 s a seed;
- ``frontal_capture``: the same file's frontal lower_t_midlip -300 capture [person 3; s + 2];
  about 20 CPU-s a seed.

Seed 1 of each case added with ``profile_rest`` and after is the test's own draw.  The cases
live in bench/spread_fitting.py, bench/spread_scan.py, bench/spread_photo.py,
bench/spread_pipeline.py and bench/spread_synthesis.py.  The photo fit's own
spread is bench/photo_study.py's (seeds) and bench/photo_kernel_spread.py's (CPU kernels).
All cases but ``registration`` take about 6 CPU-minutes over five seeds, most of it the scan
and photo fits (``photo_fit`` about 16 s a seed, ``frontal_capture`` 20, ``profile`` 2.5).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# the tests' thread counts (tests/conftest.py), set before numpy loads: a figure measured
# here is the one the test computes
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "2")

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

from _seeds import seed_list  # noqa: E402
import spread_fitting as fitting  # noqa: E402
import spread_photo as photo  # noqa: E402
import spread_pipeline as pipeline  # noqa: E402
import spread_scan as scan  # noqa: E402
import spread_synthesis as synthesis  # noqa: E402

CASES = {f.__name__: f for f in (fitting.scan_cheek, fitting.scan_top, fitting.scan_mesh, fitting.nricp_hole,
                                  fitting.nricp_landmarks, fitting.nricp_large, fitting.nricp_reverse, fitting.icp,
                                  fitting.triangulate, fitting.cameras, fitting.color_match, fitting.profile,
                                  scan.profile_rest, scan.stray_returns, scan.clutter_bare, photo.photo_fit,
                                  photo.cameras_pair, photo.synth_photos, pipeline.scan_metrics,
                                  pipeline.scanner_normals, pipeline.subject_colours, pipeline.speech_marks,
                                  synthesis.prior, synthesis.prior_widen, synthesis.color, synthesis.capture_rest,
                                  synthesis.registration, synthesis.frontal_capture)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-5", help="a range (1-5) or a list (1,3,4)")
    ap.add_argument("cases", nargs="*", help="default: all of " + ", ".join(CASES))
    a = ap.parse_args(argv)
    seeds = seed_list(a.seeds)
    for name in a.cases or CASES:
        rows = [CASES[name](s) for s in seeds]
        print(f"## {name} (seeds {a.seeds})")
        for key in rows[0]:
            vals = np.array([r.get(key, np.nan) for r in rows], float)
            cells = " ".join(f"{v:.4g}" for v in vals)
            print(f"  {key}: {cells}   range {np.nanmin(vals):.4g}-{np.nanmax(vals):.4g}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
