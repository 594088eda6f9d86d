"""Multi-seed evidence for the photo fit's start and labelling constants, from one fit per seed:
OUTLINE_REFIT_PX and OUTLINE_WEIGHTS (fitting.photo.pose), MIN_ISLAND and PRE_ROUNDS
(fitting.photo.rounds).  Prints one JSON line per seed and the Markdown tables of
docs/tuning_constants_photo.md.

    PYTHONPATH=. .venv/bin/python bench/photo_start_study.py [--seeds 1-14] [-o rows.json]
    PYTHONPATH=. .venv/bin/python bench/photo_start_study.py --tables rows.json
    PYTHONPATH=. .venv/bin/python bench/photo_start_study.py --seeds 8-8 --pre-rounds 1 -o pre1.json

Each seed is a synthetic person at the default photo settings (as ``photo_study.py
--formats`` makes them).  Its fit runs with every start forced (OUTLINE_REFIT_PX = inf, so
the grid's own pose is the first start and the three outline starts, one per
OUTLINE_WEIGHTS, follow; GOOD_COVER = inf, so all four run), and records, without changing
any value the product uses:

* the grid pose's outline offset (px, the quantity OUTLINE_REFIT_PX thresholds);
* per start: its cover (share of junctions labelled, what GOOD_COVER and best_start
  compare; also per photo, and counted on the labelable face only:
  fitting.photo.evidence.face_cover), whether its evidence passes, and the share of its
  labels that are right against the truth (front / side); the start the product keeps is
  then rebuilt from those figures with the real OUTLINE_REFIT_PX and GOOD_COVER
  (fitting.photo.starts.best_start's rule);
* per start, the front view's last labelling redone with min_island 1, 2, 3, 4, 5 (the
  rest of the fit uses MIN_ISLAND): labels kept, and how many of the dropped ones were right;
* per outline start, the outline distance (median px over both views) before and after
  each of the PRE_ROUNDS outline-only deformations.

Takes ~1-2 CPU-minutes per seed (four label/deform runs).
"""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from _seeds import seed_list  # noqa: E402

ISLAND_SIZES = (1, 2, 3, 4, 5)
LOG: dict = {}


def _right(labels: np.ndarray, junctions: np.ndarray, truth: dict, view: str) -> np.ndarray:
    """(J,) bool: labelled and right (helpers.photo_truth.label_accuracy's rule)."""
    from scipy.spatial import cKDTree

    from helpers.photo_truth import visible_nodes

    tuv, tvis = visible_nodes(truth, view)
    _, cand = visible_nodes(truth, view, min_cos=0.0, tol_mm=3.0)
    cand |= tvis
    out = np.zeros(len(labels), bool)
    L = np.flatnonzero(labels >= 0)
    if len(L):
        idx = np.flatnonzero(cand)
        _, n = cKDTree(tuv[cand]).query(junctions[L])
        out[L] = cand[labels[L]] & (idx[n] == labels[L])
    return out


def _median_px(d: dict) -> float | None:
    m = [x["median"] for x in d.values() if x["median"] is not None]
    return float(np.median(m)) if m else None


@contextlib.contextmanager
def _instrumented():
    """Force every start and log the compared quantities (module attributes, restored)."""
    from fitting.photo import outline, pose, rounds, starts

    # replaced where they are looked up: rounds imports label_view and outline_only_deform by name
    old = (pose.OUTLINE_REFIT_PX, starts.best_start, rounds.label_view, rounds.outline_only_deform)
    best0, label0, pre0 = old[1:]

    def best_start(sts, run, n_j, good_cover=starts.GOOD_COVER, sec=None, covers=None, passes=None):
        def run_logged(M):
            LOG["starts"].append({"islands": [], "pre": []})
            result = run(M)
            LOG["starts"][-1]["result"] = result
            LOG["starts"][-1]["passes"] = passes is None or bool(passes(result))
            return result
        return best0(sts, run_logged, n_j, np.inf, sec, covers, None)

    def label_view(junctions, jedges, pred, pred_ok, adj, options=None, **kw):
        out = label0(junctions, jedges, pred, pred_ok, adj, options, **kw)
        if kw.get("min_island", 1) > 1 and LOG["starts"]:
            LOG["starts"][-1]["islands"].append(
                {k: label0(junctions, jedges, pred, pred_ok, adj, options, **{**kw, "min_island": k})[0]
                 for k in ISLAND_SIZES})
        return out

    def pre_deform(cams, outlines, rest, Vcur, F, occ, on_outline, *a, **kw):
        from headmodel.geometry import vertex_normals
        V = pre0(cams, outlines, rest, Vcur, F, occ, on_outline, *a, **kw)
        rec = LOG["starts"][-1]["pre"]
        if not rec:
            rec.append(_median_px(outline.outline_distance(cams, outlines, Vcur, vertex_normals(Vcur, F), occ,
                                                           on_outline)))
        # the occluder's Face rows (fit_rounds set them to Vcur) moved with the new shape
        occ_V = occ[0].copy()
        k = next(i for i in np.flatnonzero(np.all(occ_V == Vcur[0], axis=1))
                 if np.array_equal(occ_V[i:i + len(Vcur)], Vcur))
        occ_V[k:k + len(V)] = V
        rec.append(_median_px(outline.outline_distance(cams, outlines, V, vertex_normals(V, F), (occ_V, occ[1]),
                                                       on_outline)))
        return V

    pose.OUTLINE_REFIT_PX, starts.best_start = np.inf, best_start
    rounds.label_view, rounds.outline_only_deform = label_view, pre_deform
    try:
        yield
    finally:
        pose.OUTLINE_REFIT_PX, starts.best_start, rounds.label_view, rounds.outline_only_deform = old


def seed_row(tmp: Path, seed: int) -> dict:
    import imageio.v3 as iio

    from fitting.photo import checks, fit_photos
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from fitting.photo.pose import OUTLINE_WEIGHTS
    from fitting.photo.rounds import MIN_ISLAND
    from fitting.photo.starts import covered
    from headmodel.generic import load_generic_head
    from helpers.photo_truth import load_truth
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",))
    subject, _ = make_subject(tmp, f"synth_{seed:04d}", seed, s)
    truth = load_truth(subject)
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    scene, fps = load_generic_head()
    LOG["starts"] = []
    old_conf = checks.check_confidence
    # replaced where the fit looks it up: fitting.photo.fit_photos imports it by name
    fit_photos.check_confidence = lambda off, sq, names: old_conf(off, sq, names, {v: np.inf for v in off}, np.inf)
    try:
        with _instrumented():
            res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                        subject / "photos" / "cameras.json", texture=False)
    finally:
        fit_photos.check_confidence = old_conf
    ip = res.metrics["initial_pose"]
    n_j = {v: len(p) for v, p in res.junctions.items()}
    names = ["grid"] + [f"w{w:g}" for w in OUTLINE_WEIGHTS]
    row = {"seed": seed, "grid_pose_outline_px": ip["grid_pose_outline_px_median"], "starts": []}
    for name, st in zip(names, LOG["starts"]):
        _, _, labels, report = st["result"]
        ok = {v: _right(labels[v], res.junctions[v], truth, v) for v in labels}
        d = {"start": name, "cover": covered(labels, n_j), "passes": st["passes"],
             "outline_px": _median_px(report["outline_px"]), "pre_outline_px": st["pre"],
             "face_cover": {v: c["share"] for v, c in report.get("face_cover", {}).items()},
             "view_cover": {v: float((labels[v] >= 0).sum() / max(1, n_j[v])) for v in labels}}
        for v in labels:
            n = int((labels[v] >= 0).sum())
            d[f"{v}_right"] = float(ok[v].sum() / max(1, n))
            d[f"{v}_wrong"] = int(n - ok[v].sum())
        if st["islands"]:
            lab = st["islands"][-1]
            r = {k: _right(lab[k], res.junctions["front"], truth, "front") for k in ISLAND_SIZES}
            d["islands"] = {k: {"labelled": int((lab[k] >= 0).sum()), "right": int(r[k].sum()),
                                "wrong": int((lab[k] >= 0).sum() - r[k].sum())} for k in ISLAND_SIZES}
        row["starts"].append(d)
    row["kept"] = kept_start(row, checks_refit_px(), MIN_ISLAND)
    return row


def checks_refit_px() -> float:
    from fitting.photo.pose import OUTLINE_REFIT_PX
    return OUTLINE_REFIT_PX


def kept_start(row: dict, refit_px: float, _min_island=None) -> str:
    """The start the product keeps (fit_steps.best_start_rounds with starts.best_start's rule)."""
    from fitting.photo.starts import GOOD_COVER

    sts = row["starts"]
    order = sts[1:] if (row["grid_pose_outline_px"] or 0) > refit_px else sts
    tried = []
    for st in order:
        tried.append(st)
        if st["cover"] >= GOOD_COVER and st["passes"]:
            return st["start"]
    pool = [s for s in tried if s["passes"]] or tried
    return max(pool, key=lambda s: s["cover"])["start"]


def _f(x, fmt="{:.2f}"):
    return "-" if x is None else fmt.format(x)


def tables(rows: list[dict]) -> str:
    out = ["| seed | grid pose outline px | refit (> 8 px) | start kept | " +
           " | ".join(f"{n}: cover / right front, side / pass" for n in ("grid", "w3", "w6", "w10")) + " |",
           "|---|---|---|---|" + "---|" * 4]
    for r in rows:
        cells = [f"{s['cover']:.2f} / {s['front_right']:.3f}, {s['side_right']:.3f} / {'y' if s['passes'] else 'n'}"
                 for s in r["starts"]]
        out.append(f"| {r['seed']} | {_f(r['grid_pose_outline_px'])} | "
                   f"{'yes' if (r['grid_pose_outline_px'] or 0) > checks_refit_px() else 'no'} | {r['kept']} | "
                   + " | ".join(cells) + " |")
    out += ["", "| seed | start | front labels at min_island 1 / 2 / 3 / 4 / 5: kept (wrong) |", "|---|---|---|"]
    for r in rows:
        for s in r["starts"]:
            if "islands" in s:
                isl = {int(k): v for k, v in s["islands"].items()}
                cells = " / ".join(f"{isl[k]['labelled']} ({isl[k]['wrong']})" for k in ISLAND_SIZES)
                out.append(f"| {r['seed']} | {s['start']} | {cells} |")
    out += ["", "| seed | start | outline px before / after each pre-round | after the fit |", "|---|---|---|---|"]
    for r in rows:
        for s in r["starts"][1:]:
            out.append(f"| {r['seed']} | {s['start']} | {' / '.join(_f(x) for x in s['pre_outline_px'])} | "
                       f"{_f(s['outline_px'])} |")
    return "\n".join(out) + "\n"


def main(argv) -> int:
    if "--tables" in argv:
        print(tables(json.loads(Path(argv[argv.index("--tables") + 1]).read_text())))
        return 0
    seeds = seed_list(argv[argv.index("--seeds") + 1] if "--seeds" in argv else "1-14")
    out = Path(argv[argv.index("-o") + 1]) if "-o" in argv else None
    if "--pre-rounds" in argv:             # the study at another PRE_ROUNDS (this run only)
        from fitting.photo import rounds
        rounds.PRE_ROUNDS = int(argv[argv.index("--pre-rounds") + 1])
    rows = json.loads(out.read_text()) if out and out.exists() else []
    done = {r["seed"] for r in rows}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            if seed in done:
                continue
            rows.append(seed_row(Path(tmp), seed))
            print(json.dumps(rows[-1]), flush=True)
            if out:
                out.write_text(json.dumps(rows, indent=1))
    print(tables(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
