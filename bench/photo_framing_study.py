"""The photo fit under the framing a person gets without a studio: a wide or a long lens,
cameras turned up to 20 degrees off the nominal front and side views, a tilted camera, a
shirt on the shoulders (synth.clothing) reaching the image's bottom edge.
Writes the "Framing" section of docs/photo_study.md.

    PYTHONPATH=. .venv/bin/python bench/photo_framing_study.py [--seeds 1-3]

Each variant photographs the synthetic person (its seed) under one change from
``synth.photos.PhotoSettings``' defaults (fov 20-28 deg vertical: a 48-66 mm lens on full
frame; cameras within 1 deg of the nominal views) and fits the PNGs as the product does
(``photo_study.photo_row``: a refusal is a row with its reason).  ~10-20 s a fit.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from _doc_sections import replace_section  # noqa: E402
from _seeds import seed_list  # noqa: E402
from photo_study import photo_row  # noqa: E402

# (name, PhotoSettings changes, camera turns); full-frame equivalents: vertical fov
# 2 atan(12 mm / f): 16 deg is 85 mm, 53 deg is 24 mm
VARIANTS = [
    ("defaults (48-66 mm)", {}, {}),
    ("85 mm lens (fov 16 deg)", {"fov_deg": (16.0, 16.0)}, {}),
    ("24 mm lens (fov 53 deg)", {"fov_deg": (53.0, 53.0)}, {}),
    ("side camera at 70 deg (20 off)", {}, {"side_yaw_deg": 20.0}),
    ("side camera at 110 deg (20 off)", {}, {"side_yaw_deg": -20.0}),
    ("front camera 20 deg to the side", {}, {"front_yaw_deg": 20.0}),
    ("cameras tilted up to 8 deg", {"jitter_deg": 8.0}, {}),
    ("a shirt, shoulders to the bottom edge", {"clothing": True}, {}),
    ("a shirt, 24 mm lens", {"clothing": True, "fov_deg": (53.0, 53.0)}, {}),
]
SECTION = "## Framing"


def framing_study(seeds, variants=None) -> list[dict]:
    """Rows of ``variants`` [(name, PhotoSettings changes, camera turns)] (VARIANTS by default) per seed."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            for name, photo_kw, patch_kw in (variants or VARIANTS):
                row, _, _ = photo_row(Path(tmp), name, seed, photo_kw, patch_kw)
                rows.append(row)
                print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}),
                      flush=True)
    return rows


def table(rows, variants=None) -> str:
    """The markdown table of ``rows``, a line per variant."""
    lines = ["| variant | fitted | face fit->truth median mm: median / worst | face p95 mm: median / worst | "
             "labels right front / side: worst | refusals |", "|---|---|---|---|---|---|"]
    for name, _, _ in (variants or VARIANTS):
        rs = [r for r in rows if r["variant"] == name]
        ok = [r for r in rs if "error" not in r]
        med = np.array([r["face_fit_to_truth_mm_median"] for r in ok])
        p95 = np.array([r["face_fit_to_truth_mm_p95"] for r in ok])
        stat = (lambda a: f"{np.median(a):.2f} / {a.max():.2f}" if len(a) else "-")
        right = (f"{min(r['front_correct'] for r in ok):.3f} / {min(r['side_correct'] for r in ok):.3f}"
                 if ok else "-")
        fails = "; ".join(f"seed {r['seed']}: {r['error']}" for r in rs if "error" in r) or "-"
        lines.append(f"| {name} | {len(ok)} / {len(rs)} | {stat(med)} | {stat(p95)} | {right} | {fails} |")
    return "\n".join(lines) + "\n"


def write_section(rows, seeds, doc: Path) -> None:
    """Replace (or append) the framing section of ``doc``, keeping every other section."""
    replace_section(doc, SECTION, f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_framing_study.py --seeds "
                    f"{seeds[0]}-{seeds[-1]}` (see its docstring): each seed photographed per variant, PNG, fitted "
                    "as the product fits (refusals with their reason).\n\n" + table(rows))


def main(argv) -> int:
    seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else [1, 2, 3]
    rows = framing_study(seeds)
    write_section(rows, seeds, ROOT / "docs" / "photo_study.md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
