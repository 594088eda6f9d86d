"""The scan conventions study's tables (issue 16): per corpus, per convention, and the face
coverage of right and wrong fits that fitting.scan.confidence's coverage limit is read from."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["write", "by_convention", "coverage_spread", "WRONG_MM", "POOR_MM", "clean"]

# a fit is wrong when its face lies this far from the truth (median): the criterion;
# poor, when over three times the worst accepted fit of the whole-head corpus (0.17 mm)
WRONG_MM, POOR_MM = 2.0, 0.5


def _med(xs, digits=3) -> str:
    return f"{np.median(xs):.{digits}f}" if len(xs) else "-"


def clean(r) -> bool:
    """Nothing over the skin, nothing beside the subject, the head seen around: the scans the
    issue's 0.3 mm scan-to-fit target is for."""
    from _scan_capture import PARTIAL_VIEWS

    return (r.get("headwear", "none") == "none" and r.get("clothing", "none") == "none"
            and r.get("extras", "none") == "none" and r["kind"] not in ("real", "cropped")
            and tuple(r.get("views_deg") or ()) not in PARTIAL_VIEWS)


def _views(r) -> str:
    v = r.get("views_deg") or []
    return " ".join(map(str, v)) or "real scan"


def by_convention(rows) -> str:
    """Success and accuracy per convention: unit, normals, views, output, what is worn, the up axis, clutter."""
    def up_axis(r):
        return r["frame"].split(",")[0] if "frame" in r and r.get("found") else "not found"

    keys = (("unit written", lambda r: r.get("true_unit") or "none"),
            ("normals in file", lambda r: "yes" if r.get("normals") else "no"),
            ("views (deg)", _views), ("written as", lambda r: r.get("output", "points")),
            ("headwear", lambda r: r.get("headwear", "none")), ("clothing", lambda r: r.get("clothing", "none")),
            ("up axis found", up_axis), ("extras", lambda r: r.get("extras", "none")))
    out = ["| convention | value | scans | frame and unit found | fits accepted | accepted with face error > 2 mm | "
           "face coverage min / median | face scan-to-fit median (mm) | face fit-to-truth median (mm) |",
           "|---|---|---|---|---|---|---|---|---|"]
    for title, key in keys:
        for v in sorted({key(r) for r in rows}):
            rs = [r for r in rows if key(r) == v]
            acc = [r for r in rs if r.get("fit") == "accepted"]
            e = [r["face_fit_to_truth_median_mm"] for r in acc if "face_fit_to_truth_median_mm" in r]
            cov = [r["face_coverage_share"] for r in rs if r.get("face_coverage_share") is not None]
            fitted = any("fit" in r for r in rs)
            out.append(f"| {title} | {v} | {len(rs)} | {sum(bool(r.get('found')) for r in rs)} | "
                       f"{len(acc) if fitted else '-'} | {sum(x > WRONG_MM for x in e) if fitted else '-'} | "
                       f"{(f'{min(cov):.2f} / {np.median(cov):.2f}') if cov else '-'} | "
                       f"{_med([r['scan_to_fit_median_mm'] for r in acc])} | {_med(e)} |")
    return "\n".join(out)


def coverage_spread(rows) -> dict:
    """Face coverage of the fits that ran to the end, right (face fit -> truth median <= 2 mm)
    and wrong, whatever the limits then said, and of the fits refused before the non-rigid
    stage for too little face (their coverage as the refusal names it)."""
    done = [r for r in rows if "face_fit_to_truth_median_mm" in r and r.get("face_coverage_share") is not None]
    right = [r for r in done if r["face_fit_to_truth_median_mm"] <= WRONG_MM]
    wrong = [r for r in done if r["face_fit_to_truth_median_mm"] > WRONG_MM]
    early = [r for r in rows if r.get("fit") == "refused" and "face_fit_to_truth_median_mm" not in r
             and r.get("face_coverage_share") is not None]

    def lo(rs):
        return None if not rs else min((r["face_coverage_share"], r["scan"]) for r in rs)

    def hi(rs):
        return None if not rs else max((r["face_coverage_share"], r["scan"]) for r in rs)

    return {"right_fits": len(right), "lowest_right": lo(right), "wrong_fits": len(wrong), "highest_wrong": hi(wrong),
            "worst_right_error_mm": max((r["face_fit_to_truth_median_mm"] for r in right), default=None),
            "poor_fits": sorted((r["face_coverage_share"], r["face_fit_to_truth_median_mm"], r["scan"]) for r in done
                                if r["face_fit_to_truth_median_mm"] > POOR_MM),
            "lowest_good": lo([r for r in done if r["face_fit_to_truth_median_mm"] <= POOR_MM]),
            "refused_for_coverage": [(r["face_coverage_share"], r["scan"]) for r in early],
            "right_below": {f"{x:.2f}": sum(r["face_coverage_share"] < x for r in right) for x in (0.5, 0.6, 0.7)}}


def _corpus_tables(rows) -> list[str]:
    lines = ["| corpus | scans | frame and unit found | refused | wrong (accepted) | median rotation error (deg) | median s |",
             "|---|---|---|---|---|---|---|"]
    fits = ["", "| corpus | scans | fits accepted | refused | accepted with face error > 2 mm | face scan-to-fit median (mm) | "
            "clean scans' face scan-to-fit median (mm) | face fit-to-truth median (mm) | worst accepted fit-to-truth "
            "median (mm) | median seconds |", "|---|---|---|---|---|---|---|---|---|---|"]
    for kind in sorted({r["kind"] for r in rows}):
        rs = [r for r in rows if r["kind"] == kind]
        found = [r for r in rs if r.get("found")]
        refused = [r for r in rs if "refused" in r]
        wrong = [r for r in rs if "refused" not in r and not r.get("found")]
        lines.append(f"| {kind} | {len(rs)} | {len(found)} | {len(refused)} | {len(wrong)} | "
                     f"{_med([r['rotation_error_deg'] for r in found], 1)} | {_med([r['seconds'] for r in rs], 1)} |")
        if any("fit" in r for r in rs):
            acc = [r for r in rs if r.get("fit") == "accepted"]
            e = [r["face_fit_to_truth_median_mm"] for r in acc if "face_fit_to_truth_median_mm" in r]
            fits.append(f"| {kind} | {len(rs)} | {len(acc)} | {len(rs) - len(acc)} | "
                        f"{sum(x > WRONG_MM for x in e)} | {_med([r['scan_to_fit_median_mm'] for r in acc])} | "
                        f"{_med([r['scan_to_fit_median_mm'] for r in acc if clean(r)])} | {_med(e)} | "
                        f"{max(e) if e else float('nan'):.3f} | {_med([r['fit_seconds'] for r in rs], 0)} |")
    return lines + (fits if len(fits) > 3 else [])


def write(rows, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "scan_conventions.json").write_text(json.dumps(rows, indent=1))
    lines = _corpus_tables(rows) + ["", by_convention(rows)]
    if any("fit" in r for r in rows):
        lines += ["", "face coverage: " + json.dumps(coverage_spread(rows))]
        for r in rows:
            if r.get("fit") == "refused" or r.get("face_fit_to_truth_median_mm", 0.0) > WRONG_MM:
                lines.append(f"- {r['scan']} ({_views(r)}, {r.get('output')}, {r.get('headwear')}): {r.get('fit')}, "
                             f"coverage {r.get('face_coverage_share')}, fit-to-truth "
                             f"{r.get('face_fit_to_truth_median_mm', '-')} mm: {r.get('fit_reason', '')}")
    (out / "scan_conventions_table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
