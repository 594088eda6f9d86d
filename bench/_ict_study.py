"""The ICT-FaceKit family of bench/capture_registration_study.py (``--family ict``, issue 17).

Per seed an ICT identity (tests/helpers/ict_family.py), its neutral scan fitted by the
pipeline's neutral fit, and its motions (by default open_jaw 360 / 720 / 1080 and
stretch_l_cornerlip 60 / 120 / 180; also raise_l_i_eyebrow, close_t_l_eyelid), each capture registered as the pipeline does it
(helpers.capture_families.register_family_case).  Per capture: the mean |registered - true|
displacement over the generic face region (the truth read at each fitted vertex's closest
point on the ICT neutral), over the vertices truly moving more than 0.5 mm, the registration's
own capture scan-to-fit median (over the scan the skin covers: the ICT neck below the generic
Face's cut left out; adt_synthesis._scan_steps.scan_to_fit) and over the scan nearest the face
region, the face's median distance to the true capture surface (the registered face
vertices against the posed ICT skin in the model frame: does the result lie on the capture
where the model has skin), seconds; per seed and motion the piecewise-linear table through the
captures against the best table with the same borders (capture_families.between_captures).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _capture_rows import capture_line  # noqa: E402
from headmodel.generic import generic_regions  # noqa: E402
from helpers.capture_families import between_captures, register_family_case  # noqa: E402
from helpers.corpora import corpora_root  # noqa: E402
from helpers.ict_family import ICT_FILE, face_to_true_surface, ict_cases, load_ict  # noqa: E402

__all__ = ["ict_study"]


def _summary(key, rows_by_seed):
    print(f"{key}: amplitude  mean error mm (min / median / max)  moving  scan-to-fit median  the face's  "
          "face to true surface")
    amps = [r["amplitude"] for r in next(iter(rows_by_seed.values()))]
    for k, amp in enumerate(amps):
        parts = []
        for name in ("mean_error_mm", "moving_mean_error_mm", "scan_to_fit_median_mm", "scan_to_face_median_mm",
                     "face_to_true_surface_mm"):
            v = np.array([rows[k][name] for rows in rows_by_seed.values()])
            parts.append(f"{v.min():.3f} / {np.median(v):.3f} / {v.max():.3f}")
        print(f"  {amp:6.0f}     " + "      ".join(parts))


def ict_study(seeds, *, options: dict, output: Path | None = None, n_points: int = 120_000,
              motions=("open_jaw", "stretch_l_cornerlip"), texture: str | None = None) -> int:
    """Run the ICT family on ``seeds`` (RegistrationOptions changes ``options``; scans of
    ``n_points`` points before the scanner's occlusion; coloured by a skin ``texture`` and
    registered with the neutral's texture when given), print per
    capture and per motion, write the rows as JSON to ``output``; 1 when the corpus is absent."""
    path = corpora_root().joinpath(*ICT_FILE)
    if not path.exists():
        print(f"no {path}: set HEADFORGE_CORPORA to the folder with ict-facekit/", file=sys.stderr)
        return 1
    ict = load_ict(path)
    face = generic_regions()["face"]
    rep, between_rep, fits = {}, {}, {}
    for seed in seeds:
        t = time.perf_counter()
        cases, fit = ict_cases(seed, ict, n_points=n_points, motions=tuple(motions), texture=texture)
        d = fit["neutral_fit_to_truth_mm"][face]
        fits[seed] = {"fit_seconds": fit["fit_seconds"], "case_seconds": time.perf_counter() - t,
                      "neutral_scan_to_fit_median_mm": fit["neutral_scan_to_fit_median_mm"],
                      "face_to_ict_neutral_median_mm": float(np.median(d)),
                      "face_to_ict_neutral_p95_mm": float(np.percentile(d, 95)),
                      "face_over_2mm_share": float((d > 2.0).mean())}
        f = fits[seed]
        print(f"seed {seed}: neutral fit {f['fit_seconds']:.1f} s, scan-to-fit median "
              f"{f['neutral_scan_to_fit_median_mm']:.3f} mm, face to the ICT neutral median "
              f"{f['face_to_ict_neutral_median_mm']:.3f} / p95 {f['face_to_ict_neutral_p95_mm']:.3f} mm "
              f"({f['face_over_2mm_share']:.1%} over 2 mm)")
        for case in cases:
            print(f"  {case.key}: " + ", ".join(f"{n} {s:.2f} (power {p:.2f}, saturation {k:.2f})"
                                              for n, s, p, k in case.motion.terms))
            rows = register_family_case(case, **options, **({"neutral_texture": case.neutral_scan} if texture else {}))
            between = between_captures(case, rows)
            for r in rows:
                r["face_to_true_surface_mm"] = face_to_true_surface(case, fit, r)
            rows = [{k: v for k, v in r.items() if k != "displacement"} for r in rows]
            rep.setdefault(case.key, {})[seed] = rows
            between_rep.setdefault(case.key, {})[seed] = between
            for r in rows:
                print(capture_line(r, "    "))
            print(f"    table through the captures (borders {between['borders']}): {between['table_mm']:.3f} mm, "
                  f"the best {between['best_mm']:.3f} mm: {between['ratio']:.2f}x")
    for key, rows_by_seed in rep.items():
        _summary(key, rows_by_seed)
        ratios = np.array([b["ratio"] for b in between_rep[key].values()])
        print(f"  between captures, table / best: {ratios.min():.1f} / {np.median(ratios):.1f} / {ratios.max():.1f}")
    if output:
        output.write_text(json.dumps({"captures": rep, "between": between_rep, "neutral_fits": fits},
                                     indent=1, default=float) + "\n")
    return 0
