"""The photo fit on photos from a second renderer (issue 18): ICT-FaceKit identities (light-stage
scans of real people, another topology) with the generic grid painted on, hair, eyes, neck,
shoulders in a shirt, the board on a stand in front of the chest, 45-55 mm lenses at 1.1-1.5 m
(further when the frame needs it), lens distortion, roll, a soft key light from the side,
a Bayer sensor's noise, sharpening and JPEG (tests/helpers/foreign_scene.py,
foreign_render.py: nothing of synth.photos).  No cameras.json: the board calibrates.

    PYTHONPATH=. .venv/bin/python bench/photo_foreign_study.py --seeds 0-11 [--jobs 2] [--doc] [--option mirror_weight=0.25]
        [--set fitting.photo.grid_detect.SPUR_WIDTHS=0] [--renders DIR]

Each seed is one person and one look (drawn from the seed: JPEG 4:2:0 at quality 85-95 on
most, 4:2:2, 4:4:4 or PNG on every fourth, no shirt on every third, a paint other than dark
blue on every fifth; on dark skin a light paint, as a painter would choose).  A row: fitted or the refusal, and the face's fit -> truth distance
(the fitted Face mapped by the true board pose against the identity's skin), also for a
refused fit with the refusals lifted (so a refusal can be told right or wrong).  --doc
replaces the section "Another renderer" of docs/photo_study.md.  Needs the ICT corpus
(HEADFORGE_CORPORA, tests/helpers/corpora.py); ~1.5 min a seed, a few seconds to fit
when its photos are already under --renders (bench/_foreign_renders.py).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from _foreign_renders import HEADS, RENDERS, rendered  # noqa: E402
from _overrides import applied, literal, parse_set  # noqa: E402
from _seeds import seed_list  # noqa: E402

_LOG = Path(tempfile.gettempdir()) / "photo_foreign_study.jsonl"


def look_for(seed: int):
    """The seed's ForeignLook and a short description of what differs from the defaults."""
    from helpers.foreign_scene import ForeignLook

    look, words = ForeignLook(size=(2400, 1600)), []
    chroma = ["4:2:2", "4:4:4", "png"][(seed // 4) % 3] if seed % 4 == 3 else "4:2:0"
    look = replace(look, chroma=chroma)
    words.append("PNG" if chroma == "png" else f"JPEG {chroma}")
    if seed % 3 == 2:
        look = replace(look, shirt=False)
        words.append("no shirt")
    if seed % 5 == 4:
        look = replace(look, paint="other")
        words.append("another paint")
    return look, ", ".join(words)


def fit_subject(subject: Path, lifted: bool, options: dict):
    """The photo fit (PhotoFitResult) of a second-renderer subject folder, with the fit's
    options (PhotoFitOptions changes); lifted: its refusals replaced by nothing, to measure
    what a refused fit would have been."""
    import imageio.v3 as iio

    from fitting.photo import fit_photos
    from headmodel.generic import load_generic_head
    from helpers.foreign_subjects import BOARD

    files = {v: next((subject / "photos").glob(f"{v}.*")) for v in ("front", "side")}
    imgs = {v: iio.imread(p) for v, p in files.items()}
    scene, fps = load_generic_head()
    # the checks replaced where the fit looks them up (fit_photos imports them by name)
    saved = {k: getattr(fit_photos, k) for k in ("check_grid", "check_labelling", "check_outline", "check_confidence")}
    if lifted:
        fit_photos.check_grid = fit_photos.check_outline = lambda *a, **k: None
        fit_photos.check_labelling = fit_photos.check_confidence = lambda *a, **k: {}
    try:
        return fit_photos.fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], BOARD, None, texture=False,
                                                paths=(files["front"].name, files["side"].name), **options)
    finally:
        for k, f in saved.items():
            setattr(fit_photos, k, f)


def _start_and_features(res) -> dict:
    """The starts a fit tried (their covers) and where it put the face's features against the
    front photo's landmarks (fitting.photo.face_features.feature_miss)."""
    ip = res.metrics.get("initial_pose", {})
    return {"start_covers": ip.get("start_covers"), "start_face_covers": ip.get("start_face_covers"),
            "face_cover": res.metrics.get("face_cover"), "feature_start": ip.get("face_features"),
            "face_features": res.metrics.get("face_features")}


def study_row(seed: int, options: dict | None = None, sets: tuple = (), renders: Path | None = None) -> dict:
    """Render (or read from renders: _foreign_renders.rendered), fit and measure one seed (see
    the module docstring); options: the fit's (fitting.photo.fit_photos.PhotoFitOptions)
    changes from its defaults; sets: ``MODULE.ATTR=VALUE`` texts (_overrides.parse_set) in
    place for the fit."""
    options = dict(options or {})
    from headmodel.errors import InputError
    from helpers.corpora import corpora_root
    from helpers.foreign_subjects import foreign_errors, ict_painted_head
    from helpers.ict_family import ICT_FILE, load_ict

    look, words = look_for(seed)
    head = ict_painted_head(load_ict(corpora_root().joinpath(*ICT_FILE)), seed, HEADS)
    row = {"seed": seed, "look": words, **({"options": options} if options else {}), **({"sets": list(sets)} if sets
                                                                                          else {})}
    t = time.perf_counter()
    subject, truth = rendered(seed, head, look, renders)
    row["render_s"] = round(time.perf_counter() - t, 1)
    row["skin_tone"] = truth["info"]["skin_tone"]
    t = time.perf_counter()
    with applied([parse_set(x) for x in sets]):
        try:
            res = fit_subject(subject, lifted=False, options=options)
            row.update(fitted=True, **foreign_errors(res, truth), **_start_and_features(res))
            row["board_rms_px"] = res.metrics["board_reprojection_rms_px"]
        except InputError as e:
            row.update(fitted=False, refusal=str(e))
            try:
                res = fit_subject(subject, lifted=True, options=options)
                lifted = {**foreign_errors(res, truth), **_start_and_features(res)}
                row.update({f"lifted_{k}": v for k, v in lifted.items()})
            except InputError as e2:
                row["lifted_refusal"] = str(e2)
    row["fit_s"] = round(time.perf_counter() - t, 1)
    return row


def _f(x) -> str:
    return "" if x is None else f"{x:.2f}"


def table(rows: list) -> str:
    n_fit = sum(r["fitted"] for r in rows)
    med = [r["face_fit_to_truth_mm_median"] for r in rows if r["fitted"]]
    lines = [f"{n_fit} of {len(rows)} fitted" + (f"; face fit -> truth median over the fitted {np.median(med):.2f} mm, "
                                                  f"worst {max(med):.2f}" if med else "") + ".", "",
             "| seed | look | skin tone | fitted | face fit->truth median / p95 mm | refused: with the refusals lifted, median / p95 mm | refusal |",
             "|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: r["seed"]):
        fit = f"{_f(r.get('face_fit_to_truth_mm_median'))} / {_f(r.get('face_fit_to_truth_mm_p95'))}" if r["fitted"] else ""
        lifted = f"{_f(r.get('lifted_face_fit_to_truth_mm_median'))} / {_f(r.get('lifted_face_fit_to_truth_mm_p95'))}" \
            if "lifted_face_fit_to_truth_mm_median" in r else r.get("lifted_refusal", "")
        lines.append(f"| {r['seed']} | {r['look']} | {r['skin_tone']:.2f} | {'yes' if r['fitted'] else 'no'} | {fit} | "
                     f"{lifted} | {r.get('refusal', '')} |")
    return "\n".join(lines)


def main(argv) -> int:
    import argparse

    from _doc_sections import replace_section

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-11")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--doc", action="store_true")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a photo-fit option (PhotoFitOptions field) changed for this run, e.g. mirror_weight=0.25")
    ap.add_argument("--set", action="append", default=[], metavar="MODULE.ATTR=VALUE",
                    help="a module constant replaced for this run, e.g. fitting.photo.grid_detect.SPUR_WIDTHS=0")
    ap.add_argument("--renders", type=Path, default=RENDERS, help="where the renders are kept for the next run")
    a = ap.parse_args(argv)
    seeds = seed_list(a.seeds)
    options = {}
    for text in a.option:
        name, _, value = text.partition("=")
        options[name] = literal(value)
    if a.doc and (options or a.set):
        raise SystemExit("--doc writes the table of the fit's defaults: leave --option and --set out")
    for text in a.set:
        parse_set(text)                   # a wrong name stops here, not in every worker
    rows = []
    _LOG.parent.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(a.jobs) as pool, _LOG.open("a") as log:
        for row in pool.map(partial(study_row, options=options, sets=tuple(a.set), renders=a.renders), seeds):
            rows.append(row)
            log.write(json.dumps(row) + "\n")
            log.flush()
            print(json.dumps(row), flush=True)
    text = table(rows)
    print(text)
    if a.doc:
        replace_section(ROOT / "docs" / "photo_study.md", "## Another renderer",
                        f"Made by `PYTHONPATH=. .venv/bin/python bench/photo_foreign_study.py --seeds {a.seeds} --doc` "
                        f"(see its docstring).\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
