"""Corpus study of the scan path (issue 16): scans in many conventions, found and fitted or not.

    .venv/bin/python bench/scan_conventions_study.py [--count 40] [--ict 20] [--busts 10] [--fit] [--out docs]
    .venv/bin/python bench/scan_conventions_study.py --rows-from run.log    (tabulate a log)

Corpus (bench/_scan_corpus): (a) synthetic heads (the generic head smoothly deformed, seeds 0..),
(b) ICT-FaceKit identities (CORPORA/ict-facekit), (c) synthetic busts (the generic head on
MakeHuman's shoulders and chest), (d) the real scans in CORPORA/real-scans (no truth: frame
checked against the README's stated convention).  Heads and busts wear, at random, the generic
head's Hair mesh, a fuller hair shell or a cap, busts a shirt with a collar.  Each is captured
(bench/_scan_capture) as a point cloud from a set of orthographic views - around, ear to ear,
front only, with the back, or partial: the front at +-30..60 degrees, one side - with a floor
disc and floaters in 30 % of them, or as a triangle mesh (synth.scanner's range grid: a
cylindrical turn or one structured-light view) written to PLY or OBJ, and then put in a random
convention (one of the 24 axis frames turned by up to 20 degrees more, mm / cm / m / in, a
shift, normals or none).  For each scan ``fitting.scan.frame.upright_scan`` runs with units
"auto"; success: rotation within 20 degrees of the truth and the unit right.  With --fit each
scan is fitted to the end (fit_neutral_to_scan, then fitting.scan.confidence's limits): accepted
or refused, face coverage, face scan-to-fit median, frame margin and, against the truth mesh
taken through the fit's scan_to_model, the face's fit -> truth median - for refused fits too,
so the coverage of right and wrong fits can be compared (bench/_scan_tables).
Writes OUT/scan_conventions.json and OUT/scan_conventions_table.md.  CORPORA: --corpora, else
$HEADFORGE_CORPORA (see tests/helpers/corpora.py); without it (b) and (d) are left out.
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

import _scan_corpus as corpus  # noqa: E402
from fitting.scan import fit_scan  # noqa: E402
from _scan_capture import MESH_VIEWS, PARTIAL_VIEWS, POINT_VIEWS, mesh_capture, point_capture  # noqa: E402
from _scan_tables import write  # noqa: E402

# shares of the corpus: meshes among captures, partial view sets among point clouds, something
# worn on generic-based heads, a shirt on busts, clutter on point clouds
MESH_SHARE, PARTIAL_SHARE, HEADWEAR_SHARE, CLOTHING_SHARE, EXTRAS_SHARE = 0.3, 0.4, 0.6, 0.5, 0.3
# cropped scans (--cropped): the cut's offset from the points' median, from a third of the face
# kept to nearly all of it, so their coverage spans the limit on both sides
CROP_MM = (-40.0, 70.0)
# fit_scan refuses a scan covering under MIN_FACE_COVERAGE of the face before the non-rigid fit;
# --open-gate lets such fits run to the end (and refuses them afterwards, as the gate would) so
# the study sees whether they would have been wrong
GATE = {"min_face_coverage": fit_scan.MIN_FACE_COVERAGE}


def _angle(R1, R2) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R1.T @ R2) - 1) / 2, -1, 1))))


def _frame_row(up, R_true, unit) -> dict:
    """The frame search's result against the truth (R_true: model -> file rotation)."""
    o = up.orientation
    err = _angle(o.rotation, R_true)
    return {"frame": o.frame, "unit": o.unit, "rotation_error_deg": round(err, 1), "score": round(o.score, 3),
            "margin": round(o.margin, 3), "head_size": round(up.head_size, 3),
            "found": bool(err < 20.0 and (unit is None or o.unit == unit))}


def _coverage_in(reason: str):
    """The face coverage a refusal before the non-rigid fit names ('covers only 35 % of the face')."""
    m = re.search(r"covers only (\d+)%", reason)
    return int(m.group(1)) / 100.0 if m else None


def _search_row(scan, R_true, unit, scene, fps) -> dict:
    from fitting.scan.frame import upright_scan
    from headmodel.errors import InputError

    t = time.perf_counter()
    try:
        row = _frame_row(upright_scan(scan, scene, fps), R_true, unit)
    except InputError as e:
        row = {"refused": str(e)}
    return {**row, "seconds": round(time.perf_counter() - t, 2)}


def _fit_row(scan, truth, R_true, unit, scene, fps) -> dict:
    """Fit to the end and judge by fitting.scan.confidence: accepted or refused, the numbers the
    limits read and, with truth (V (n, 3) mm, F, model -> file (4, 4)), the face's fit -> truth
    median (mm), whether the fit was accepted or not."""
    from fitting.rigid import transform_points
    from fitting.scan.confidence import FitRefused, fit_confidence
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from headmodel.errors import InputError
    from headmodel.generic import generic_regions
    from headmodel.surface_distance import point_to_surface

    face = generic_regions()["face"]
    t = time.perf_counter()
    try:
        res = fit_neutral_to_scan(scene, fps, scan, face_mask=face)
    except InputError as e:
        up = e.upright if isinstance(e, FitRefused) else None
        row = {} if up is None else _frame_row(up, R_true, unit)
        if up is None:
            row["refused"] = str(e)
        return {**row, "fit": "refused", "fit_reason": str(e)[:200], "face_coverage_share": _coverage_in(str(e)),
                "fit_seconds": round(time.perf_counter() - t, 1), "seconds": round(time.perf_counter() - t, 1)}
    m = res.metrics
    conf = fit_confidence(m)
    row = {**_frame_row(res.upright, R_true, unit), "seconds": m["stage_seconds"]["orient_s"],
           "fit": "refused" if conf["reasons"] else "accepted", "confidence": conf["confidence"],
           "face_coverage_share": round(m["face_coverage_share"], 3),
           "scan_to_fit_median_mm": round(m["scan_to_fit_mm"]["median"], 3),
           "frame_margin": m["scan_frame"].get("margin"), "frame_score": m["scan_frame"].get("score"),
           "fit_seconds": round(time.perf_counter() - t, 1)}
    reasons = conf["reasons"]
    if m["face_coverage_share"] < GATE["min_face_coverage"]:   # what fit_scan's gate would have said
        reasons = [f"the scan covers only {m['face_coverage_share']:.0%} of the face (need "
                   f"{GATE['min_face_coverage']:.0%}; fitted with the gate open)"] + reasons
        row["fit"] = "refused"
    if reasons:
        row["fit_reason"] = "; ".join(reasons)[:200]
    if truth is not None:
        V, F, model_to_file = truth
        Vt = transform_points(res.scan_to_model @ model_to_file, V)
        d = point_to_surface(res.scene.world_points("Face")[face], Vt, F)[0]
        row["face_fit_to_truth_median_mm"] = round(float(np.median(d)), 3)
        row["face_fit_to_truth_p95_mm"] = round(float(np.percentile(d, 95)), 3)
    return row


def _draw_capture(subject, rng, folder):
    """The subject dressed and captured in a random way; returns (Capture, what it wears)."""
    if subject.kind == "cropped":
        return point_capture(subject.V, subject.F, (-45, 0, 45), rng, extras=False, normals=bool(rng.random() < 0.5),
                             crop=(rng.uniform(0, 360), rng.uniform(*CROP_MM))), {"headwear": "none", "clothing": "none"}
    generic_based = subject.deform is not None
    wear = "none"
    if generic_based and rng.random() < HEADWEAR_SHARE:
        wear = corpus.HEADWEAR[1 + rng.integers(len(corpus.HEADWEAR) - 1)]
    clothing = subject.kind == "bust" and rng.random() < CLOTHING_SHARE
    V, F = corpus.dress(subject, wear, clothing)
    normals = bool(rng.random() < 0.5)
    if rng.random() < MESH_SHARE:
        view = MESH_VIEWS[rng.integers(len(MESH_VIEWS))]
        cap = mesh_capture(V, F, view, rng, folder, suffix=(".ply", ".obj")[rng.integers(2)], normals=normals)
    else:
        sets = PARTIAL_VIEWS if rng.random() < PARTIAL_SHARE else POINT_VIEWS
        cap = point_capture(V, F, sets[rng.integers(len(sets))], rng, extras=bool(rng.random() < EXTRAS_SHARE),
                            normals=normals)
    return cap, {"headwear": wear, "clothing": "shirt + collar" if clothing else "none"}


def study(count: int, ict: int, seed: int = 0, fit: bool = False, busts: int = 0, cropped: int = 0,
          first_cropped: int = 200) -> list[dict]:
    from fitting.scan.cleaning import load_scan
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    rng = np.random.default_rng(seed)
    rows = []
    groups = (corpus.synthetic_subjects(count), corpus.ict_subjects(ict), corpus.bust_subjects(busts),
              corpus.synthetic_subjects(cropped, first=first_cropped, kind="cropped"))
    # interleaved, so a study stopped early (--rows-from) still holds every kind
    subjects = [s for group in itertools.zip_longest(*groups) for s in group if s is not None]
    with tempfile.TemporaryDirectory() as tmp:
        for s in subjects:
            cap, worn = _draw_capture(s, rng, Path(tmp))
            M = cap.model_to_file
            R = M[:3, :3] / np.cbrt(np.linalg.det(M[:3, :3]))
            unit = cap.info["true_unit"]
            row = {"scan": s.name, "kind": s.kind, **cap.info, **worn}
            if fit:
                row.update(_fit_row(cap.scan, (s.V, s.F, M), R, unit, scene, fps))
            else:
                row.update(_search_row(cap.scan, R, unit, scene, fps))
            rows.append(row)
            print(json.dumps(row), flush=True)
    real = corpus.CORPORA / "real-scans"
    for f, unit in (("lee_perry_smith_head.obj", "m"), ("demosthenes_bust.obj", None)):
        if (real / f).is_file():
            scan = load_scan(real / f, "auto")
            row = {"scan": f, "kind": "real", "true_unit": unit, "views_deg": [], "normals": False,
                   "output": "OBJ mesh", "headwear": "real scan", "clothing": "real scan", "extras": "none"}
            row.update(_fit_row(scan, None, np.eye(3), unit, scene, fps) if fit
                       else _search_row(scan, np.eye(3), unit, scene, fps))
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--ict", type=int, default=20)
    ap.add_argument("--busts", type=int, default=10, help="synthetic busts (MakeHuman shoulders and chest)")
    ap.add_argument("--cropped", type=int, default=0,
                    help="synthetic heads (seeds 200..) scanned in front and cut across the face at random")
    ap.add_argument("--first-cropped", type=int, default=200, help="the cropped heads' first seed")
    ap.add_argument("--open-gate", action="store_true",
                    help="fit scans below fit_scan.MIN_FACE_COVERAGE to the end too (then refused)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--fit", action="store_true", help="also fit each scan to the end (slow)")
    ap.add_argument("--corpora", type=Path, help="the optional corpora folder (real-scans/, ict-facekit/)")
    ap.add_argument("--rows-from", type=Path, help="tabulate the JSON rows of an earlier run's log instead")
    a = ap.parse_args()
    if a.corpora:
        corpus.CORPORA = a.corpora
    if a.open_gate:
        fit_scan.MIN_FACE_COVERAGE = 0.0
    if a.rows_from:
        rows = [json.loads(x) for x in a.rows_from.read_text().splitlines() if x.startswith("{")]
    else:
        rows = study(a.count, a.ict, seed=a.seed, fit=a.fit, busts=a.busts, cropped=a.cropped,
                     first_cropped=a.first_cropped)
    write(rows, a.out)
