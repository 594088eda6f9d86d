"""The photo fit through a distorting lens, three ways: distortion stated in cameras.json,
found from the board (no cameras.json), and ignored (no cameras.json, k1 held at 0: the fit
before fitting/photo/lens.py).  Prints one line per seed and way; docs/photo_study.md's
"Lens distortion" table is made from them.

    PYTHONPATH=. .venv/bin/python bench/photo_lens_study.py 1,2,3 -0.2 53     # seeds, k1, vertical fov deg
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import imageio.v3 as iio  # noqa: E402

import fitting.photo.fit_photos as fit_photos  # noqa: E402
from headmodel.generic import load_generic_head  # noqa: E402
from helpers.photo_truth import load_truth, shape_errors  # noqa: E402
from synth.photos import PhotoSettings  # noqa: E402
from synth.subject import SynthSettings, make_subject  # noqa: E402

WAYS = ("stated", "board", "ignored")


def main(argv) -> int:
    if len(argv) != 4 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(argv) > 1 and argv[1] in ("-h", "--help") else 2
    seeds = [int(s) for s in argv[1].split(",")]
    k1, fov = float(argv[2]), float(argv[3])
    real = fit_photos.undistorted_photos
    scene, fps = load_generic_head()
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                              export_formats=("obj",), photos=replace(PhotoSettings(), lens_k1=k1, fov_deg=(fov, fov)))
            subject, _ = make_subject(Path(tmp), "lens", seed, s)
            truth = load_truth(subject)
            imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
            for way in WAYS:
                fit_photos.undistorted_photos = real if way != "ignored" else (lambda im, cj, board=None: (im, cj, {}))
                cams = subject / "photos" / "cameras.json" if way == "stated" else None
                res = fit_photos.fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"], cams,
                                                       texture=False)
                e = shape_errors(res, truth, subject / "truth")
                found = {v: round(d["dist"][0], 3) for v, d in res.metrics["lens_distortion_removed"].items()}
                print(f"seed {seed} k1 {k1} fov {fov} {way}: face median {e['face_fit_to_truth_mm_median']:.3f} "
                      f"p95 {e['face_fit_to_truth_mm_p95']:.3f} mm, k1 removed {found}", flush=True)
    fit_photos.undistorted_photos = real
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
