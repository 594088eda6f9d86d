"""Seconds to generate one synthetic subject (identity, scan, photos, captures, truth), stage by stage.

Baseline: the neutral scan stage alone (a cylindrical scan of the truth head at the default
0.5 deg x 0.8 mm), measured in the same run; the table gives every stage and the whole
subject as a ratio to it.  Target here: the whole subject under 10 s.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def main() -> None:
    from pipeline.synth.generic import load_generic
    from pipeline.synth.subject import SynthSettings, make_subject

    g = load_generic()
    s = SynthSettings()
    with tempfile.TemporaryDirectory() as tmp:
        make_subject(Path(tmp), "warm", 1, s, generic=g)           # imports, target caches
        t0 = time.perf_counter()
        path, times = make_subject(Path(tmp), "bench", 2, s, generic=g)
        total = time.perf_counter() - t0
        n_caps = len(list((path / "captures").glob("*.obj")))
        size_mb = sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6
    base = times["scan"]
    print(f"  one subject: {n_caps} captures (+ a scan each), photos {s.photos.size[0]}x{s.photos.size[1]}, "
          f"{size_mb:.0f} MB on disk")
    print(f"  {'stage':<12}{'seconds':>9}{'x scan':>9}")
    for k, v in times.items():
        print(f"  {k:<12}{v:>9.2f}{v / base:>9.2f}")
    print(f"  {'total':<12}{total:>9.2f}{total / base:>9.2f}   (target < 10 s: {'met' if total < 10 else 'MISSED'})")


if __name__ == "__main__":
    main()
