"""Seconds to generate one synthetic subject (identity, scan, photos, captures, truth), stage by stage.

Baselines, measured in the same run: the neutral scan stage (a cylindrical scan of the truth
head at 0.5 deg x 0.8 mm), to which every stage is given as a ratio; and the same subject made
in a child process with single-threaded BLAS/OpenMP (OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=1),
which on a shared 2-core machine is often the steadier of the two.  Wall and CPU seconds are
both printed: CPU time does not grow when other people's jobs take the cores.
Target: the whole default subject under 10 s.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _one(seed: int) -> dict:
    """Make one default subject after a warm-up; {'wall', 'cpu', stage: seconds, 'captures', 'mb'}."""
    from headmodel.makehuman.generic import load_generic
    from synth.subject import SynthSettings, make_subject

    g = load_generic()
    s = SynthSettings()
    with tempfile.TemporaryDirectory() as tmp:
        make_subject(Path(tmp), "warm", seed + 100, SynthSettings(keys=("open_jaw",)), generic=g)
        t0, c0 = time.perf_counter(), time.process_time()
        path, times = make_subject(Path(tmp), "bench", seed, s, generic=g)
        out = {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, **times,
               "n_captures": len(list((path / "captures").glob("*.obj"))),
               "mb": sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6}
    return out


def main() -> None:
    here = Path(__file__).resolve()
    r = _one(2)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    code = f"import sys, json; sys.path.insert(0, {str(here.parent)!r}); import bench_synth as b; print(json.dumps(b._one(2)))"
    child = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=here.parents[1])
    single = json.loads(child.stdout.strip().splitlines()[-1]) if child.returncode == 0 else None
    base = r["scan"]
    print(f"  one default subject: {r['n_captures']} captures (+ a scan each), 2000x1500 photos, {r['mb']:.0f} MB")
    print(f"  {'stage':<12}{'wall s':>9}{'x scan':>9}")
    for k in ("identity", "scan", "photos", "captures", "truth"):
        print(f"  {k:<12}{r[k]:>9.2f}{r[k] / base:>9.2f}")
    print(f"  {'total':<12}{r['wall']:>9.2f}{r['wall'] / base:>9.2f}   CPU {r['cpu']:.2f} s   "
          f"(target < 10 s: {'met' if r['wall'] < 10 else 'missed'})")
    if single:
        print(f"  single-threaded BLAS: total {single['wall']:.2f} s wall, CPU {single['cpu']:.2f} s "
              f"= {single['wall'] / r['wall']:.2f} x default")
    else:
        print(f"  single-threaded run failed: {child.stderr.strip().splitlines()[-1:]}")


if __name__ == "__main__":
    main()
