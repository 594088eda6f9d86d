"""``make bench``: every bench/bench_*.py module's ``main()`` in turn, each printing a table.

Benchmarks are measurements, not tests: each compares against a named baseline in the same
run and reports a ratio, since this machine is noisy.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    here = Path(__file__).parent
    # the project's packages first: a bench that puts tests/ on the path would otherwise make
    # tests/pipeline (no __init__.py) a namespace package shadowing an editable install's
    sys.path.insert(0, str(here.parent))
    only = set(argv)
    failed = 0
    for path in sorted(here.glob("bench_*.py")):
        if only and path.stem.removeprefix("bench_") not in only:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        print(f"\n=== {path.stem} ===", flush=True)
        t0 = time.perf_counter()
        try:
            spec.loader.exec_module(mod)
            mod.main()
        except Exception as e:  # a broken benchmark must not hide the others
            failed += 1
            print(f"  FAILED: {type(e).__name__}: {e}")
        print(f"  ({time.perf_counter() - t0:.1f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
