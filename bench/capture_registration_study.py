"""Capture registration on a motion family the generic ADT does not contain (issue 17).

    PYTHONPATH=. .venv/bin/python bench/capture_registration_study.py [--family hinge|lip|ict|ict-jaw|ict-smile]
        [--seeds 0-4] [--amplitudes 360,720,1080] [--rest | --no-rest] [--points 120000] [--motions K,..]
        [--texture plain|freckled|dotted [--no-flow] [--marks]] [--set MODULE.ATTR=VALUE] [-o report.json]

Per seed a subject of the family (tests/helpers/capture_families.py: the generic head
reshaped; ``hinge``: the lower face turned about a random pivot and axis by a power law of
the open_jaw amplitude; ``lip``: the skin round the left lip corner moved along a curved path
by a power law of the stretch_l_cornerlip amplitude, default amplitudes 60,120,180; posed,
noisy range scans; ``ict``: an ICT-FaceKit identity, its neutral scan fitted by the pipeline, its
expressions combined nonlinearly for open_jaw and stretch_l_cornerlip, tests/helpers/ict_family.py
and bench/_ict_study.py; ``ict-jaw`` / ``ict-smile``: an ICT identity's open_jaw /
stretch_l_cornerlip motion transferred onto a reshaped generic head by the closest points of
the generic head fitted to the identity, helpers.ict_family.ict_transfer_case, so the
neutral is exact as in hinge and lip; the ICT ones need the corpus, see tests/helpers/corpora.py).  Each capture scan is registered as the pipeline does it
(adt_synthesis.registration.register_scan from its FAP's motion family, measured against
the neutral scan registered the same way, adt_synthesis.personalize); reported per capture:
the mean |registered - true| displacement over the face region (the neutral is exact, so
vertices correspond), over the vertices that truly move more than 0.5 mm, and the capture
scan-to-fit median; per seed, the piecewise-linear table through the registered captures
against the truth every 30 FAP units and against the best table with the same borders
(helpers.capture_families.between_captures).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _capture_rows import capture_line  # noqa: E402
from _overrides import applied, parse_set  # noqa: E402
from _seeds import seed_list  # noqa: E402
from helpers.capture_families import between_captures, hinge_case, lip_corner_case, register_family_case  # noqa: E402
from adt_synthesis.skin_marks import MarkOptions  # noqa: E402
from helpers.skin_textures import TEXTURES  # noqa: E402
from _ict_study import ict_study  # noqa: E402



def _transferred(key):
    """make(seed, amplitudes, n_points=, texture=) of the ICT motion ``key`` on a synthetic head."""
    def make(seed, amplitudes, *, n_points, texture):
        from helpers.corpora import corpora_root
        from helpers.ict_family import ICT_FILE, ict_transfer_case, load_ict

        return ict_transfer_case(seed, load_ict(corpora_root().joinpath(*ICT_FILE)), amplitudes, key=key,
                                 n_points=n_points, texture=texture)
    return make


FAMILIES = {"hinge": (hinge_case, "360,720,1080"), "lip": (lip_corner_case, "60,120,180"),
            "ict-jaw": (_transferred("open_jaw"), "360,720,1080"),
            "ict-smile": (_transferred("stretch_l_cornerlip"), "60,120,180")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=sorted(FAMILIES) + ["ict"], default="hinge")
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--amplitudes", help="FAP amplitudes of the captures (the family's own by default)")
    ap.add_argument("--rest", dest="rest", action="store_true", default=None,
                    help="force the final stage that rests the registration on the capture")
    ap.add_argument("--no-rest", dest="rest", action="store_false", help="the registration without it")
    ap.add_argument("--motions", default="open_jaw,stretch_l_cornerlip",
                    help="ict: the FAPs captured (also raise_l_i_eyebrow, close_t_l_eyelid)")
    ap.add_argument("--points", type=int, default=120_000, help="points per scan (before occlusion; default 120000)")
    ap.add_argument("--texture", choices=TEXTURES, help="coloured scans: a skin texture moving with the skin")
    ap.add_argument("--no-flow", dest="flow", action="store_false",
                    help="with --texture: leave the texture-flow step out (the registration without it)")
    ap.add_argument("--marks", action="store_true",
                    help="with --texture: the skin-marks step too (adt_synthesis.skin_marks; "
                         "a subject's marks = true)")
    ap.add_argument("--set", action="append", default=[], metavar="MODULE.ATTR=VALUE",
                    help="a module constant replaced for this run (a gate opened or shut: "
                         "adt_synthesis.prior_fit.MIN_GAIN=0); repeatable")
    ap.add_argument("-o", "--output", type=Path)
    a = ap.parse_args(argv)
    with applied([parse_set(t) for t in a.set]):
        return _run(a)


def _run(a) -> int:
    """The study of the parsed arguments ``a``."""
    options = {} if a.rest is None else {"rest_on_capture": a.rest}
    if not a.flow:
        options["texture_flow"] = None
    if a.marks:
        options["marks"] = MarkOptions()
    if a.family == "ict":
        return ict_study(seed_list(a.seeds), options=options, output=a.output, n_points=a.points,
                         motions=a.motions.split(","), texture=a.texture)
    make, default_amps = FAMILIES[a.family]
    amps = tuple(float(x) for x in (a.amplitudes or default_amps).split(","))
    rep, between_rep = {}, {}
    for seed in seed_list(a.seeds):
        case = make(seed, amps, n_points=a.points, texture=a.texture)
        rows = register_family_case(case, **options, **({"neutral_texture": case.neutral_scan} if a.texture else {}))
        between = between_captures(case, rows)
        rows = [{k: v for k, v in r.items() if k != "displacement"} for r in rows]
        rep[seed] = rows
        between_rep[seed] = between
        h = case.motion
        if a.family == "hinge":
            print(f"seed {seed}: pivot {np.round(h.pivot, 1)}, axis {np.round(h.axis, 2)}, "
                  f"{h.max_angle:.3f} rad, power {h.power:.2f}")
        elif a.family.startswith("ict-"):
            print(f"seed {seed}: ICT terms {h.terms}")
        else:
            print(f"seed {seed}: along {np.round(h.along, 1)}, bend {np.round(h.bend, 1)}, radius {h.radius:.1f} mm, "
                  f"power {h.power:.2f}")
        for r in rows:
            print(capture_line(r, f"  {case.key} "))
        print(f"  table through the captures (borders {between['borders']}): {between['table_mm']:.3f} mm "
              f"from the truth every 30 units, the best table {between['best_mm']:.3f} mm: "
              f"{between['ratio']:.2f}x")
    print("amplitude  mean error mm (min / median / max over seeds)  moving  scan-to-fit median  the face's")
    for k, amp in enumerate(amps):
        col = lambda key: np.array([rows[k][key] for rows in rep.values()])  # noqa: E731
        cols = [col(k) for k in ("mean_error_mm", "moving_mean_error_mm", "scan_to_fit_median_mm",
                                 "scan_to_face_median_mm")]
        print(f"{amp:6.0f}     " + "      ".join(f"{c.min():.3f} / {np.median(c):.3f} / {c.max():.3f}" for c in cols))
    ratios = np.array([b["ratio"] for b in between_rep.values()])
    print(f"between captures, table / best: {ratios.min():.2f} / {np.median(ratios):.2f} / {ratios.max():.2f}")
    if a.output:
        a.output.write_text(json.dumps({"captures": rep, "between": between_rep}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
