#!/usr/bin/env python3
"""Build the generic head's own ADT (headmodel/data/generic_head/generic_head.adt).

    tools/build_generic_adt.py [--makehuman headmodel/data/makehuman] [-o headmodel/data/generic_head/generic_head.adt]

Every parameter (66 low-level FAPs, 14 visemes, 6 expressions) is synthesized by
adt_synthesis.synthesizer from deformed exports of the generic head (adt_synthesis/generic_adt/:
mouth, eyes, face, composites), plus the TEMPORAL blocks.  Checks before writing: the
tables validate against the scene, and every feature point moves as its FAP says
(adt_synthesis/generic_adt/checks.py); a failed check writes nothing and exits 1.
Deterministic: the same generic head and assets give the same file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from adt_synthesis.generic_adt import build_adt, check_adt, load_context

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--makehuman", type=Path, default=None, help="the MakeHuman assets folder")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "headmodel" / "data" / "generic_head" / "generic_head.adt")
    a = ap.parse_args(argv)
    from headmodel.adt import dumps, validate
    from headmodel.atomic import atomic_write_text

    t0 = time.time()
    ctx = load_context(None if a.makehuman is None else str(a.makehuman))
    adt = build_adt(ctx, progress=lambda s: print(f"  {s.fap:2d} {s.name:22s} at {s.amplitudes}", flush=True))
    validate(adt, ctx.scene)
    problems = check_adt(adt, ctx)
    for p in problems:
        print(f"check failed: {p}", file=sys.stderr)
    if problems:
        return 1
    text = dumps(adt)
    atomic_write_text(a.out, text)
    a.out.chmod(0o644)
    n_low = len({t.fap for t in adt.tables if t.fap >= 3})
    print(f"wrote {a.out}: {len(text) / 1e6:.2f} MB, {len(adt.tables)} tables ({n_low} low-level, "
          f"{sum(t.fap == 1 for t in adt.tables)} visemes, {sum(t.fap == 2 for t in adt.tables)} expressions), "
          f"{len(adt.temporal)} TEMPORAL blocks, {time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
