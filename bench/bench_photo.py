"""Photo-fit bench: seconds per photo subject, stage by stage, and what the time buys.

Subject: a synthetic subject of ``synth`` (seed 1, front + side 2000 x 1500 photos,
the same photos ``headforge synth -n 1 --seed 1 --neutral photos`` writes); made once into
a temporary folder, or BENCH_PHOTO_SUBJECT=DIR reuses one.
Rows: ``fit_neutral_to_photos`` stage by stage with the default deformation (the soft
biharmonic that meets points and rays), then the whole fit with the thin-plate RBF and with
RBF-then-biharmonic.  Baselines, in the same run: the calibration stage alone (what a
board-only pipeline would cost) and the other deformations (time and accuracy).  Accuracy: label share correct (truth), face-region
fit-to-truth surface distance and feature-point error (mm), against the issue's targets.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

# the project before tests/: tests/pipeline (no __init__.py) would otherwise be found first, as a
# namespace package, by a process whose `pipeline` comes from an editable install
sys.path[:0] = [str(Path(__file__).resolve().parent.parent), str(Path(__file__).resolve().parent.parent / "tests")]

TARGET_S = 20.0


def _subject(tmp: Path) -> Path:
    env = os.environ.get("BENCH_PHOTO_SUBJECT")
    if env:
        return Path(env)
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",))
    return make_subject(tmp, "synth_0001", 1, s)[0]


def _fit(subject: Path, **kw):
    import imageio.v3 as iio

    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    t = time.perf_counter()
    res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], board,
                                subject / "photos" / "cameras.json", **kw)
    return res, time.perf_counter() - t


def _accuracy(res, subject: Path) -> dict:
    from fitting.photo.fit_photos import default_unlabelled
    from helpers.photo_truth import label_accuracy, load_truth, shape_errors

    truth = load_truth(subject)
    face = truth["scene"].node("Face")
    ears = default_unlabelled(face.triangles(), len(face.points))[truth["nodes"]]
    out = shape_errors(res, truth, subject / "truth")
    for v in ("front", "side"):
        a = label_accuracy(res.labels[v], res.junctions[v], truth, v, exclude=ears)
        out[f"{v}_labels_correct_share"] = a["correct_share"]
        out[f"{v}_resolvable_labelled_share"] = a["resolvable_labelled_share"]
        out[f"{v}_junction_error_px_median"] = a["junction_error_px_median"]
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subject = _subject(Path(tmp))
        print(f"  subject {subject.name}: made in {time.perf_counter() - t:.1f} s")
        _fit(subject, texture=False)                      # warm the imports and caches
        res, total = _fit(subject)
        alt = {name: _fit(subject, deformation=name) for name in ("rbf", "rbf+biharmonic")}
        acc = {"biharmonic": _accuracy(res, subject)}
        acc.update({name: _accuracy(r, subject) for name, (r, _) in alt.items()})
    st = res.metrics["stage_seconds"]
    print(f"  {'stage':24s} {'seconds':>8s} {'share':>7s}")
    for k, v in st.items():
        print(f"  {k:24s} {v:8.2f} {v / total:7.1%}")
    print(f"  {'total (2 photos)':24s} {total:8.2f}   target <= {TARGET_S:.0f} s per subject: "
          f"{'met' if total <= TARGET_S else 'MISSED'}")
    cal = st["calibration_s"]
    print(f"  baseline calibration alone: {cal:.2f} s -> whole fit is x{total / max(cal, 1e-9):.0f}")
    for name, (r, t) in alt.items():
        d = r.metrics["stage_seconds"]["deform_s"]
        print(f"  baseline {name} deformation: whole fit {t:.2f} s, deform {d:.2f} s "
              f"(default deform {st['deform_s']:.2f} s, x{st['deform_s'] / max(d, 1e-9):.1f})")
    print(f"  board reprojection rms {res.metrics['board_reprojection_rms_px']:.3f} px (target <= 1)")
    targets = {"front_labels_correct_share": ">= 0.98", "side_labels_correct_share": ">= 0.98",
               "face_fit_to_truth_mm_median": "<= 1.0", "face_fit_to_truth_mm_p95": "<= 3.0",
               "feature_point_error_mm_median": "<= 2.0"}
    names = list(acc)
    print(f"  {'accuracy':34s} " + " ".join(f"{n:>15s}" for n in names) + "  target")
    for k in acc[names[0]]:
        print(f"  {k:34s} " + " ".join(f"{acc[n][k]:15.3f}" for n in names) + f"  {targets.get(k, '')}")


if __name__ == "__main__":
    main()
