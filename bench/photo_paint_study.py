"""The photo fit with the grid painted in other colours than the default dark blue, as PNG
and as JPEG quality 90 4:2:0 (the subject's own writer).  Writes the "Paint colours"
section of docs/photo_study.md.

    PYTHONPATH=. .venv/bin/python bench/photo_paint_study.py [--seeds 1-3] [--paints black,green]

Each synthetic person (``synth.photos.PhotoSettings`` defaults, its own skin tone) is
photographed once per paint; the fit is run as the product runs it (``photo_study.fit_row``:
its checks and its second paint), and a refused one again with its last check's bounds
lifted, so that its errors show.
About 15-35 s a fit (the paint search adds ~5 s a view when the paint is not blue).
"""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from _doc_sections import replace_section  # noqa: E402
from _seeds import seed_list  # noqa: E402
from photo_study import fit_row  # noqa: E402

# sRGB colours (0-1) as synth.photos takes them; names as a person buys them
PAINTS = {"dark blue (default)": (0.06, 0.08, 0.28), "black": (0.04, 0.04, 0.05),
          "green": (0.05, 0.22, 0.08), "maroon": (0.30, 0.04, 0.08), "purple": (0.22, 0.05, 0.30),
          "white": (0.92, 0.92, 0.90), "yellow": (0.85, 0.75, 0.10)}
SECTION = "## Paint colours"


def paint_study(seeds, paints) -> list[dict]:
    import imageio.v3 as iio

    from helpers.photo_truth import load_truth
    from synth.files import write_image
    from synth.photos import PhotoSettings
    from synth.subject import SynthSettings, make_subject

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            for paint in paints:
                s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                                  export_formats=("obj",), photos=replace(PhotoSettings(), paint_color=PAINTS[paint]))
                subject, _ = make_subject(Path(tmp), f"p{list(PAINTS).index(paint)}_{seed:04d}", seed, s)
                truth = load_truth(subject)
                png = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
                jpg = {v: iio.imread(write_image(Path(tmp) / f"{v}_q90", png[v], "jpg", 90)) for v in png}
                tone = json.loads((subject / "truth" / "cameras.json").read_text())["appearance"]["skin_tone"]
                for fmt, imgs in (("png", png), ("jpg", jpg)):
                    row = {**fit_row(paint, seed, subject, imgs, truth, fmt), "format": fmt, "skin_tone": tone}
                    rows.append(row)
                    print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}),
                          flush=True)
    return rows


def _summary(rows, paints) -> str:
    lines = ["| paint | photos | accepted | face fit->truth median mm: median / worst | face p95 mm: median / worst | refusals |",
             "|---|---|---|---|---|---|"]
    for paint in paints:
        for fmt in ("png", "jpg"):
            rs = [r for r in rows if r["variant"] == paint and r["format"] == fmt]
            ok = [r for r in rs if "error" not in r and "refused" not in r]
            med = np.array([r["face_fit_to_truth_mm_median"] for r in ok])
            p95 = np.array([r["face_fit_to_truth_mm_p95"] for r in ok])
            stat = (lambda a: f"{np.median(a):.2f} / {a.max():.2f}" if len(a) else "-")
            fails = "; ".join(f"seed {r['seed']}: {r.get('error') or r['refused']}" for r in rs if r not in ok) or "-"
            name = "PNG" if fmt == "png" else "JPEG q90 4:2:0"
            lines.append(f"| {paint} | {name} | {len(ok)} / {len(rs)} | {stat(med)} | {stat(p95)} | {fails} |")
    return "\n".join(lines) + "\n"


def write_section(rows, seeds, paints, doc: Path) -> None:
    """Replace (or append) the paint section of ``doc``, keeping every other section."""
    body = (f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_paint_study.py --seeds "
            f"{seeds[0]}-{seeds[-1]}` (see its docstring): each person photographed once per paint, fitted as "
            "PNG and as JPEG q90 4:2:0.  Paint colours (sRGB, 0-1, as synth.photos takes them): "
            + ", ".join(f"{p} {PAINTS[p]}" for p in paints) + ".  Skin tones of the seeds: "
            + ", ".join(sorted({f"{r['seed']}: {r['skin_tone']:.2f}" for r in rows})) + " (0 light, 1 dark).\n\n"
            + _summary(rows, paints))
    replace_section(doc, SECTION, body)


def main(argv) -> int:
    seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else [1, 2, 3]
    paints = argv[argv.index("--paints") + 1].split(",") if "--paints" in argv else list(PAINTS)
    unknown = [p for p in paints if p not in PAINTS]
    if unknown:
        raise SystemExit(f"unknown paint(s) {unknown}; known: {list(PAINTS)}")
    rows = paint_study(seeds, paints)
    out = Path("/tmp/photo_paint_rows.json")
    out.write_text(json.dumps(rows, indent=1))
    write_section(rows, seeds, paints, ROOT / "docs" / "photo_study.md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
