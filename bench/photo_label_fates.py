"""Where the photo fit's labels are lost, on the second renderer (issue 18): every junction that
lies on a true grid node, and what the fit's last labelling did with it.

    PYTHONPATH=. HEADFORGE_CORPORA=... .venv/bin/python bench/photo_label_fates.py --seeds 0-11 \\
        [--renders DIR] [--figures DIR] [--set MODULE.ATTR=VALUE]

Each seed's photos (bench/_foreign_renders.py, kept under --renders) are fitted with the
refusals lifted (bench/photo_foreign_study.py), and the last labelling of the start the fit
kept is read back.  A junction is *on a node* when it lies within 3 px of a grid node's true
projection that the photo shows (bench/photo_spur_study.py's truth).  Its fate, per photo:

- right: labelled with that node;
- wrong: labelled with another node;
- never labelled: the node is one the fit leaves out by design (the ears' region grown by two
  rings, and the Face's cut at the neck: fitting.photo.rounds.default_unlabelled);
- not predicted: the fit predicts the node hidden or facing away (under
  fitting.photo.rounds.LABEL_MIN_COS);
- crowded: predicted under the round's least spacing from another node (merged paint);
- unlabelled, the prediction near (under half the node's predicted spacing from the
  junction) or far (half a spacing or more: the fitted shape is off there by about a node).

Also the junctions that lie on no node, and those within 3 px / 5 px of any node (the
junctions' own placement), and the lifted fit's face error against the truth.  --figures
writes each seed's front photo with its junctions ringed in their fate's colour
(docs/photo_label_fates.png is seed 1's).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]
from _foreign_renders import RENDERS  # noqa: E402
from _overrides import applied, parse_set  # noqa: E402
from _seeds import seed_list  # noqa: E402

NEAR_PX = 3.0
FATES = ("right", "wrong", "never labelled", "not predicted", "crowded", "unlabelled, prediction near", "unlabelled, prediction far")


def _kept_calls(subject: Path):
    """(fit result, {view: (args, kwargs)} of the labelling call that gave its labels)."""
    import fitting.photo.rounds as rounds
    from photo_foreign_study import fit_subject

    calls, label = [], rounds.label_view

    def spy(*a, **k):
        out = label(*a, **k)
        calls.append((a, k, out[0]))
        return out

    rounds.label_view = spy
    try:
        res = fit_subject(subject, lifted=True, options={})
    finally:
        rounds.label_view = label
    kept = {}
    for view, lab in res.labels.items():
        kept[view] = next((a, k) for a, k, out in reversed(calls)
                          if len(out) == len(lab) and np.array_equal(out, lab) and np.array_equal(a[0], res.junctions[view]))
    return res, kept


def junction_fates(args: tuple, kwargs: dict, uv_true: np.ndarray, shown: np.ndarray,
                   allowed: np.ndarray) -> tuple[list, dict]:
    """([fate or None per junction], placement figures) for one photo's labelling call
    (fitting.photo.grid_label.label_view's args and kwargs) against the true node pixels
    uv_true (N, 2) and shown (N,) bool; allowed (N,) bool the nodes the fit may label.  A
    junction on no node has the fate None ('labelled off a node' when it carries a label)."""
    from scipy.spatial import cKDTree

    from fitting.photo.grid_label import label_view, local_spacing

    J, _, pred, pred_ok = args[:4]
    labels, uv = label_view(*args, **kwargs)
    spacing = np.full(len(uv), np.inf)
    spacing[pred_ok] = local_spacing(uv[pred_ok])
    shown_idx = np.flatnonzero(shown)
    d, nn = cKDTree(uv_true[shown_idx]).query(J)
    node = np.where(d < NEAR_PX, shown_idx[nn], -1)
    out = []
    for j, b in enumerate(node.tolist()):
        if b < 0:
            out.append("labelled off a node" if labels[j] >= 0 else None)
        elif labels[j] >= 0:
            out.append("right" if labels[j] == b else "wrong")
        elif not allowed[b]:
            out.append("never labelled")
        elif not pred_ok[b]:
            out.append("not predicted")
        elif spacing[b] < kwargs["min_spacing_px"]:
            out.append("crowded")
        else:
            far = np.linalg.norm(uv[b] - J[j]) >= 0.5 * spacing[b]
            out.append("unlabelled, prediction " + ("far" if far else "near"))
    d_any, _ = cKDTree(uv_true).query(J)
    return out, {"within 3 / 5 px of any node": [round(float((d_any < t).mean()), 2) for t in (3.0, 5.0)],
                 "node spacing px (median)": round(float(np.median(spacing[np.isfinite(spacing)])), 1)}


def fates(args: tuple, kwargs: dict, uv_true: np.ndarray, shown: np.ndarray, allowed: np.ndarray) -> dict:
    """Counts of FATES and the placement figures of :func:`junction_fates` (same arguments)."""
    each, placement = junction_fates(args, kwargs, uv_true, shown, allowed)
    n = Counter(each)
    return {"junctions": len(each), "on a node": sum(n[f] for f in FATES), **{f: n[f] for f in FATES},
            "off nodes labelled": n["labelled off a node"], **placement}


COLOURS = {"right": (40, 200, 40), "wrong": (230, 30, 30), "unlabelled, prediction far": (255, 150, 0),
           "unlabelled, prediction near": (255, 230, 0), "crowded": (190, 90, 255)}
"""RGB of the fates the figure draws (the others are left out)."""


def figure(subject: Path, view: str, each: list, junctions: np.ndarray, out: Path, scale: float = 2.0) -> None:
    """The photo's head, scaled, with a ring per junction in the colour of its fate (COLOURS)."""
    import cv2
    import imageio.v3 as iio

    img = np.ascontiguousarray(iio.imread(next((subject / "photos").glob(f"{view}.*")))[..., :3])
    drawn = [(p, COLOURS[f]) for p, f in zip(junctions, each) if f in COLOURS]
    if not drawn:
        return
    P = np.array([p for p, _ in drawn])
    (x0, y0), (x1, y1) = np.maximum(P.min(0) - 30, 0).astype(int), (P.max(0) + 30).astype(int)
    crop = cv2.resize(img[y0:y1, x0:x1], None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    for p, c in drawn:
        cv2.circle(crop, tuple(int(round(v)) for v in (np.asarray(p) - (x0, y0)) * scale), int(3 * scale), c, 2)
    iio.imwrite(out, crop)


def study_row(seed: int, renders: Path, ict, gm, figure_dir: Path | None = None) -> dict:
    from fitting.photo.fit_steps import vertices_allowed
    from helpers.foreign_subjects import foreign_errors
    from photo_spur_study import foreign_truth
    import pickle

    subject, nodes = foreign_truth(seed, renders, ict, gm)
    truth = pickle.loads((renders / f"truth_{seed}.pkl").read_bytes())
    res, kept = _kept_calls(subject)
    F = res.scene.node("Face").triangles()
    allowed = vertices_allowed(None, F, len(res.scene.node("Face").points))[gm.nodes]
    row = {"seed": seed, **{k: round(v, 2) for k, v in foreign_errors(res, truth).items()}}
    for view, (a, k) in kept.items():
        row[view] = fates(a, k, *nodes[view], allowed)
        if figure_dir is not None and view == "front":
            each, _ = junction_fates(a, k, *nodes[view], allowed)
            figure(subject, view, each, res.junctions[view], Path(figure_dir) / f"label_fates_{seed}_{view}.png")
    return row


def table(rows: list) -> str:
    head = ["seed", "photo", "on a node", *FATES, "off nodes labelled", "within 3 / 5 px", "spacing px", "face median / p95 mm"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        for v in ("front", "side"):
            f = r[v]
            out.append("| " + " | ".join(str(x) for x in [
                r["seed"], v, f["on a node"], *[f[k] for k in FATES], f["off nodes labelled"],
                " / ".join(f"{x:.2f}" for x in f["within 3 / 5 px of any node"]), f["node spacing px (median)"],
                f"{r['face_fit_to_truth_mm_median']:.2f} / {r['face_fit_to_truth_mm_p95']:.2f}"]) + " |")
    tot = Counter()
    for r in rows:
        for v in ("front", "side"):
            tot.update({k: r[v][k] for k in ("on a node", *FATES)})
    out.append("| all | both | " + " | ".join(f"{tot[k]} ({tot[k] / max(1, tot['on a node']):.0%})" if k != "on a node"
                                          else str(tot[k]) for k in ("on a node", *FATES)) + " | | | | |")
    return "\n".join(out)


def main(argv=None) -> int:
    from photo_spur_study import corpus_and_grid

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-11")
    ap.add_argument("--renders", type=Path, default=RENDERS)
    ap.add_argument("--set", action="append", default=[], metavar="MODULE.ATTR=VALUE")
    ap.add_argument("--figures", type=Path, default=None, help="a folder for each seed's front photo with its fates")
    a = ap.parse_args(argv)
    ict, gm = corpus_and_grid()
    rows = []
    with applied([parse_set(x) for x in a.set]):
        for seed in seed_list(a.seeds):
            rows.append(study_row(seed, a.renders, ict, gm, a.figures))
            print(json.dumps(rows[-1]), flush=True)
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
