"""Where the neutral scan fit puts the generic head's mouth on real people's faces.

    PYTHONPATH=. HEADFORGE_CORPORA=CORPORA .venv/bin/python bench/ict_mouth_fit_study.py [--seeds 0-19]

(CORPORA: the folder holding ``ict-facekit/``, tests/helpers/corpora.py.)  Per seed the ICT-FaceKit
identity of ``helpers.ict_family.ict_transfer_case`` (the same random draw), its clean range
scan (120k points, unposed) fitted by ``fitting.scan.fit_scan.fit_neutral_to_scan`` as the
pipeline does.  Reported: the fitted inner lips' midpoints (feature points 2.2 upper, 2.3
lower; a lower lip above the upper is a folded mouth), the height of ICT's own mouth slit on
the midline (where its jawOpen shape jumps from the upper lip's ~1 mm to the jaw's ~20 mm),
the fitted mouth's offset from it, and which profile features the fit used as constraints.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]

from _seeds import seed_list  # noqa: E402
from _synthetic_scan import range_scan  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from fitting.scan.cleaning import ScanCloud  # noqa: E402
from fitting.scan.fit_scan import fit_neutral_to_scan  # noqa: E402
from headmodel.errors import InputError  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from helpers.corpora import corpora_root  # noqa: E402
from helpers.ict_family import ICT_FILE, ict_displacement, ict_identity, load_ict, random_open_jaw  # noqa: E402


def _slit_height(Vi: np.ndarray, moved: np.ndarray, near: np.ndarray) -> float:
    """y of ICT's mouth slit on the midline near ``near`` (3,): halfway between the lowest
    barely moving vertex and the highest strongly moving one in front of the mouth."""
    mid = (np.abs(Vi[:, 0] - near[0]) < 2.0) & (np.abs(Vi[:, 1] - near[1]) < 30) & (Vi[:, 2] > near[2] - 15)
    big = moved[mid] > 0.5 * moved[mid].max()
    ys = Vi[mid, 1]
    return 0.5 * (ys[~big].min() + ys[big].max()) if big.any() and (~big).any() else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-19")
    a = ap.parse_args(argv)
    ict = load_ict(corpora_root().joinpath(*ICT_FILE))
    generic, fps = load_generic_head()
    print("seed  2.2 y  2.3 y  folded mm  slit y  mouth - slit mm  2.2 from (confidence)  profile constraints")
    for seed in seed_list(a.seeds):
        rng = np.random.default_rng([seed, 1717])              # ict_transfer_case's draw
        motion = random_open_jaw(rng)
        head = ict_identity(ict, rng, names=sorted({t[0] for t in motion.terms}))
        P, N, pose, _ = range_scan(head.V, head.F, n_points=120_000, noise_mm=0.0, pose_deg=(0.0, 0.0, 0.0),
                                   seed=seed)
        try:
            fit = fit_neutral_to_scan(generic, fps, ScanCloud(P, N), face_mask=generic_regions()["face"])
        except InputError as e:
            print(f"{seed:4d}  refused: {e}")
            continue
        Vi = transform_points(fit.scan_to_model @ pose, head.V)
        Vf = fit.scene.world_points("Face")
        up, lo = Vf[fps["2.2"].vertex], Vf[fps["2.3"].vertex]
        slit = _slit_height(Vi, np.linalg.norm(ict_displacement(head, motion, 1080.0), axis=1), up)
        report = fit.metrics["feature_points_used"]
        used = sorted(report)
        mouth = report.get("2.2", {})
        src = f"{mouth.get('source', '-')} ({mouth.get('confidence', 0.0):.2f})"
        print(f"{seed:4d}  {up[1]:6.1f} {lo[1]:6.1f}  {max(lo[1] - up[1], 0.0):8.1f}  {slit:6.1f}  "
              f"{up[1] - slit:+14.1f}  {src:>20s}  {' '.join(used)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
