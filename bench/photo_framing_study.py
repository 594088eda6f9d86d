"""The photo fit under the framing a person gets without a studio: a wide or a long lens,
cameras turned up to 20 degrees off the nominal front and side views, a tilted camera, a
shirt on the shoulders (synth.clothing) reaching the image's bottom edge; with ``--more``,
the head off-centre in the frame and a forearm over part of the board.
Writes the "Framing" section of docs/photo_study.md (``--more``: its subsection
"Head off-centre, board partly hidden"; a plain run keeps the subsections).

    PYTHONPATH=. .venv/bin/python bench/photo_framing_study.py [--seeds 1-3] [--more] [> log]
    PYTHONPATH=. .venv/bin/python bench/photo_framing_study.py [--more] --from-log log

``--from-log`` writes the section from the rows a run printed (a JSON object a line).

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
from _doc_sections import replace_section, replace_subsection, subsections  # noqa: E402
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
# the cameras aimed 120 mm to the right of and 80 mm below the middle of the head and the
# board: the head's centre lands at about (0.27, 0.26) of the front picture's width and
# height (0.40, 0.37 by default) and fills 0.43 of its height (0.53)
OFF_CENTRE = {"aim_offset_mm": (120.0, -80.0)}
# a forearm over the board's quarter nearer the person: of the 24 ChArUco corners, about 12
# stay detectable in the front view and 16 in the side view (seed 21 of the synth tests)
COVERED = {"board_cover": 0.25}
MORE = [
    ("head in the upper-left third (cameras aimed 120 mm right, 80 mm down)", OFF_CENTRE, {}),
    ("a forearm over a quarter of the board", COVERED, {}),
    ("both: head off-centre, board partly hidden", {**OFF_CENTRE, **COVERED}, {}),
    # 40 %: the front view keeps about 8 of 24 corners, the least a calibration takes
    ("a forearm over 40 % of the board", {"board_cover": 0.4}, {}),
    # the off-centre head is ~0.81 as tall in the picture (the camera stands back): the same
    # head size centred tells what the position costs apart from the size
    ("control: centred, 1620 x 1215 px (the head as small as off-centre)", {"size": (1620, 1215)}, {}),
]
MORE_HEADING = "### Head off-centre, board partly hidden"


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


def logged_rows(path: Path) -> list[dict]:
    """The study rows a run printed to ``path`` (its JSON lines; other lines are skipped)."""
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.startswith("{")]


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
    """Replace (or append) the framing section of ``doc``, keeping every other section and the
    section's own subsections (``--more``'s)."""
    kept = subsections(doc, SECTION)
    replace_section(doc, SECTION, f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_framing_study.py --seeds "
                    f"{seeds[0]}-{seeds[-1]}` (see its docstring): each seed photographed per variant, PNG, fitted "
                    "as the product fits (refusals with their reason).\n\n" + table(rows) + kept)


def write_more(rows, seeds, doc: Path) -> None:
    """Replace (or add) the subsection of ``MORE``'s rows in the framing section of ``doc``."""
    replace_subsection(doc, SECTION, MORE_HEADING, "\n\nMade by `PYTHONPATH=. .venv/bin/python "
                       f"bench/photo_framing_study.py --seeds {seeds[0]}-{seeds[-1]} --more`: the cameras aimed "
                       f"{OFF_CENTRE['aim_offset_mm'][0]:.0f} mm to the right of and "
                       f"{-OFF_CENTRE['aim_offset_mm'][1]:.0f} mm below the middle of the head and the board "
                       "(`PhotoSettings.aim_offset_mm`; each stands back until both are in its frame), and a "
                       "skin-coloured forearm (a box 30 mm thick, 5 mm in front of the board, up from below) over "
                       f"{COVERED['board_cover']:.0%} of the board's width on the side nearer the person "
                       "(`PhotoSettings.board_cover`, `synth.board.board_cover_box`).\n\n" + table(rows, MORE))


def main(argv) -> int:
    more = "--more" in argv
    if "--from-log" in argv:
        rows = logged_rows(Path(argv[argv.index("--from-log") + 1]))
        seeds = sorted({r["seed"] for r in rows})
    else:
        seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else [1, 2, 3]
        rows = framing_study(seeds, MORE if more else None)
    (write_more if more else write_section)(rows, seeds, ROOT / "docs" / "photo_study.md")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
