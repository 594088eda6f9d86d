"""Does scan far from the head move a capture's registration?  (issue 17)

    PYTHONPATH=. .venv/bin/python bench/capture_torso_study.py [--seeds 0-6] [--amplitude 720] [--points 60000]

Per seed a hinge-jaw capture (tests/helpers/capture_families.hinge_case) registered as the
pipeline does it (from the open_jaw family of the generic table), alone and with a torso
30-330 mm under the Face, six times the capture's points (tests/helpers/torso.py).  Prints
the face's and the lips' vertices' distance between the two registrations (p95, max) and
the face's mean error against the truth, alone and with the torso.  docs/capture_registration.md,
"A capture scan that reaches beyond the model", keeps the table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _seeds import seed_list  # noqa: E402
from adt_synthesis.prior_family import motion_prior  # noqa: E402
from adt_synthesis.registration import register_scan  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from headmodel import adt as adt_mod  # noqa: E402
from headmodel.faps import fap_number  # noqa: E402
from headmodel.generic import generic_dir, generic_regions  # noqa: E402
from helpers.capture_families import hinge_case  # noqa: E402
from helpers.torso import with_torso  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-6")
    ap.add_argument("--amplitude", type=float, default=720.0)
    ap.add_argument("--points", type=int, default=60_000)
    a = ap.parse_args(argv)
    regions = generic_regions()
    face, lips = regions["face"], regions["lips"]
    generic = adt_mod.read(generic_dir() / "generic_head.adt")
    print("seed  face p95 / max mm  lips p95 / max mm  face mean error alone / with the torso mm  family fit kept")
    for seed in seed_list(a.seeds):
        case = hinge_case(seed, (a.amplitude,), n_points=a.points)
        cap = case.captures[0]
        prior = motion_prior(generic, fap_number(case.key), case.key, a.amplitude, case.scene.node("Face").points,
                             case.fapu)

        def reg(scan):
            return register_scan(case.scene, scan, rigid_mask=regions["rigid"], scan_to_model_guess=case.scan_to_model,
                                 feature_points=case.feature_points, prior=prior)
        alone, wide = reg(cap.scan), reg(with_torso(case, cap.scan))
        M = case.scene.world_matrix("Face")
        V0 = case.scene.world_points("Face")
        truth = case.truth(a.amplitude)
        d = np.linalg.norm(alone.points["Face"] - wide.points["Face"], axis=1)
        err = [np.linalg.norm(transform_points(M, r.points["Face"]) - V0 - truth, axis=1)[face].mean()
               for r in (alone, wide)]
        kept = [r.metrics.get("prior_fit", {}).get("accepted") for r in (alone, wide)]
        print(f"{seed:4d}  {np.percentile(d[face], 95):.3f} / {d[face].max():.3f}      "
              f"{np.percentile(d[lips], 95):.3f} / {d[lips].max():.3f}      {err[0]:.3f} / {err[1]:.3f}"
              f"                              {kept[0]} / {kept[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
