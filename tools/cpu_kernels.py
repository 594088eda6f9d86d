#!/usr/bin/env python3
"""Run tests as another CPU would compute them: the suite under emulated CPU kernels.

One machine cannot be two CPUs, but most of what differs between them in this project's
arithmetic is which SIMD kernels the libraries pick: OpenBLAS by ``OPENBLAS_CORETYPE``,
numpy's own loops by ``NPY_DISABLE_CPU_FEATURES``, numba by ``NUMBA_CPU_NAME``.  Each kernel
set sums in another order and rounds differently, as an older or newer CPU would.

    tools/cpu_kernels.py [--kernels native,sandybridge,haswell] [pytest args ...]

runs ``pytest`` once per kernel set and prints a table of the outcomes; docs/thresholds.md
records a run.  Exit status 1 when any kernel set fails.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time

_AVX2_UP = "AVX2 FMA3 AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
KERNELS = {
    "native": {},
    # a 2011 CPU: AVX but no AVX2/FMA anywhere
    "sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge", "NPY_DISABLE_CPU_FEATURES": _AVX2_UP,
                    "NUMBA_CPU_NAME": "sandybridge"},
    # a 2013 CPU: AVX2 and FMA, no AVX-512
    "haswell": {"OPENBLAS_CORETYPE": "Haswell", "NUMBA_CPU_NAME": "haswell"},
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kernels", default="native,sandybridge", help="comma-separated: " + ", ".join(KERNELS))
    a, rest = ap.parse_known_args(argv)
    rows, failed = [], False
    for name in a.kernels.split(","):
        env = dict(os.environ, **KERNELS[name])
        t0 = time.time()
        r = subprocess.run([sys.executable, "-m", "pytest", *rest], env=env, capture_output=True, text=True)
        tail = [ln for ln in r.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
        fails = [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
        rows.append((name, tail[-1] if tail else f"exit {r.returncode}", time.time() - t0, fails))
        failed |= r.returncode != 0
    print("| kernels | outcome | s |\n| --- | --- | --- |")
    for name, outcome, sec, fails in rows:
        print(f"| {name} | {outcome.strip('= ')} | {sec:.0f} |")
        for f in fails:
            print(f"|  | {f} | |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
