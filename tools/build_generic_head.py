#!/usr/bin/env python3
"""Build the generic head (headmodel/data/generic_head/) from the CC0 MakeHuman assets.

    tools/build_generic_head.py --makehuman headmodel/data/makehuman -o headmodel/data/generic_head [--renders docs]

The build is deterministic: the same assets give the same arrays, vertex order and images.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

from headmodel.generic_build import build_head, make_scene, render_all, write_all


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--makehuman", type=Path, required=True, help="the MakeHuman assets folder")
    ap.add_argument("-o", "--out", type=Path, required=True, help="output folder (headmodel/data/generic_head)")
    ap.add_argument("--renders", type=Path, default=None, help="also render the pictures into this folder")
    a = ap.parse_args(argv)
    mh = a.makehuman
    base = mh / "3dobjs" / "base.obj"
    if not base.is_file():
        print(f"{base}: not found (expected the MakeHuman assets folder)", file=sys.stderr)
        return 2
    head = build_head(mh)
    scene = make_scene(head)
    prov = {"source": "MakeHuman 1.x community assets (CC0 1.0), makehumancommunity/makehuman "
                      "a8bc2d54ff0ac92e78ff71431b1023eda42bf482, makehuman/data/",
            "files": {str(f.relative_to(mh)): _sha(f) for f in
                      (base, mh / "eyes/high-poly/high-poly.mhclo", mh / "eyes/high-poly/high-poly.obj",
                       mh / "eyes/materials/brown_eye.png")},
            "script": "tools/build_generic_head.py"}
    meta = write_all(head, scene, a.out, mh, prov)
    for k, v in meta["nodes"].items():
        print(f"{k:11s} {v['vertices']:6d} vertices {v['faces']:6d} faces")
    print("FAPU (mm): " + ", ".join(f"{k} {v:.2f}" for k, v in meta["fapu_mm"].items()))
    if a.renders is not None:
        for path in render_all(a.out, a.renders):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
