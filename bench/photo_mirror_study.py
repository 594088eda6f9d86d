"""The photo fit with and without the mirror prior (fitting.photo.symmetry): the far half of
the face, seen by the front photo alone, given its depth from the near half's reflection.

Each seed (default photo settings, PNG, its cameras.json) is fitted once per weight; one line
per fit, then the table of docs/photo_study.md's "Mirror prior" (with ``--doc``).  Also the
truth's own asymmetry per seed: the gap between each face vertex and its mirror twin's
reflection after the best rigid fit of the mirrored face (median / p95 mm).

    PYTHONPATH=. .venv/bin/python bench/photo_mirror_study.py --seeds 1-14 --weights 0,0.25 [--doc docs/photo_study.md]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]

import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402

from _doc_sections import replace_section  # noqa: E402
from _seeds import seed_list  # noqa: E402
from fitting.photo.fit_photos import fit_neutral_to_photos  # noqa: E402
from fitting.photo.symmetry import mirror_nodes  # noqa: E402
from fitting.rigid import transform_points, umeyama  # noqa: E402
from headmodel.errors import InputError  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from helpers.photo_truth import load_truth, shape_errors  # noqa: E402
from synth.photos import PhotoSettings  # noqa: E402
from synth.subject import SynthSettings, make_subject  # noqa: E402

HEADING = "## Mirror prior"


def asymmetry(V: np.ndarray, twin: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(k,) mm: each vertex idx of V (n, 3) against its twin's (twin (n,)) reflection, the
    mirrored face rigidly fitted to the face first (fitting.rigid.umeyama)."""
    A, B = V[idx], (V[twin] * [-1.0, 1.0, 1.0])[idx]
    return np.linalg.norm(A - transform_points(umeyama(B, A, with_scale=False), B), axis=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-14")
    ap.add_argument("--weights", default="0,0.25")
    ap.add_argument("--doc", type=Path)
    a = ap.parse_args(argv)
    seeds, weights = seed_list(a.seeds), [float(w) for w in a.weights.split(",")]
    scene, fps = load_generic_head()
    face = np.flatnonzero(generic_regions()["face"])
    Vg = scene.world_points("Face")
    twin = mirror_nodes(Vg, np.arange(len(Vg)))          # the generic head is MakeHuman's symmetric mesh
    rows = []
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                              export_formats=("obj",), photos=PhotoSettings())
            subject, _ = make_subject(Path(tmp), f"synth_{seed:04d}", seed, s)
            truth = load_truth(subject)
            Vt = truth["scene"].world_points("Face")
            gap = asymmetry(Vt, twin, face[twin[face] >= 0])
            imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
            row = {"seed": seed, "gap": (float(np.median(gap)), float(np.percentile(gap, 95)))}
            for w in weights:
                try:
                    res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                                subject / "photos" / "cameras.json", texture=False, mirror_weight=w)
                except InputError as e:
                    row[w] = f"refused ({str(e).split(':')[0]})"
                else:
                    e = shape_errors(res, truth, subject / "truth")
                    row[w] = (e["face_fit_to_truth_mm_median"], e["face_fit_to_truth_mm_p95"])
                print(seed, w, row[w], flush=True)
            rows.append(row)
    body = table(rows, seeds, weights)
    print(body)
    if a.doc:
        replace_section(a.doc, HEADING, body)
    return 0


def _cell(x) -> str:
    return x if isinstance(x, str) else f"{x[0]:.2f} / {x[1]:.2f}"


def table(rows: list[dict], seeds: list[int], weights: list[float]) -> str:
    head = " | ".join(f"mirror_weight {w:g}: face median / p95 mm" for w in weights)
    out = [f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_mirror_study.py --seeds {seeds[0]}-{seeds[-1]} "
           f"--weights {','.join(f'{w:g}' for w in weights)}` (see its docstring).\n",
           f"| seed | the truth's asymmetry median / p95 mm | {head} |", "|---" * (2 + len(weights)) + "|"]
    for r in rows:
        out.append(f"| {r['seed']} | {r['gap'][0]:.2f} / {r['gap'][1]:.2f} | "
                   + " | ".join(_cell(r[w]) for w in weights) + " |")
    for w in weights:
        fits = [r[w] for r in rows if not isinstance(r[w], str)]
        if fits:
            p95 = np.array([f[1] for f in fits])
            out.append(f"\nmirror_weight {w:g}: {len(fits)} fitted, face median over seeds "
                       f"{np.median([f[0] for f in fits]):.2f} mm, p95 over 2 mm on {int((p95 > 2).sum())}, "
                       f"median p95 {np.median(p95):.2f} mm.")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.exit(main())
