"""How far a photo's ChArUco corners sit off its camera model, right and wrong: the spread
behind fitting.photo.checks.MAX_BOARD_RMS_PX.

Each seed is photographed through several lenses (20-85 mm equivalents, radial k1 -0.2 to
+0.05) and framings (a shirt, a forearm over the board, the head off-centre, cast shadows) and its board calibrated the product's way (``undistorted_photos`` then
``calibrate_pair``): with the subject's own cameras.json, with none (the board calibrates,
k1 from the board when it shows), and as JPEG q75 4:2:0 with none.  Then the camera models a
user gets wrong: cameras.json's focal lengths 10 % long, its distortion left out, or no
cameras.json with k1 held at 0 (the fit before fitting/photo/lens.py).  No fit runs: the
corners' RMS is all this measures (fits of the wrong models: docs/photo_study.md, "Camera
model", from bench/photo_lens_study.py).

    PYTHONPATH=. .venv/bin/python bench/photo_camera_model_study.py --seeds 1-10 [--doc docs/photo_study.md]
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import tempfile
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]

import cv2  # noqa: E402
import imageio.v3 as iio  # noqa: E402
import numpy as np  # noqa: E402

from _doc_sections import replace_section, subsections  # noqa: E402
from _seeds import seed_list  # noqa: E402
from fitting.photo.cameras import calibrate_pair  # noqa: E402
from fitting.photo.checks import MAX_BOARD_RMS_PX  # noqa: E402
from fitting.photo.lens import undistorted_photos  # noqa: E402
from headmodel.errors import InputError  # noqa: E402
from helpers.photo_truth import load_truth  # noqa: E402
from synth.photos import PhotoSettings  # noqa: E402
from synth.subject import SynthSettings, make_subject  # noqa: E402

LENSES = {
    "20-28 deg (the default)": {},
    "53 deg (24 mm)": {"fov_deg": (53.0, 53.0)},
    "16 deg (85 mm)": {"fov_deg": (16.0, 16.0)},
    "53 deg, k1 -0.2": {"lens_k1": -0.2, "fov_deg": (53.0, 53.0)},
    "40 deg, k1 -0.1": {"lens_k1": -0.1, "fov_deg": (40.0, 40.0)},
    "28 deg, k1 -0.05": {"lens_k1": -0.05, "fov_deg": (28.0, 28.0)},
    "16 deg, k1 +0.05": {"lens_k1": 0.05, "fov_deg": (16.0, 16.0)},
    "default, a shirt": {"clothing": True},
    "default, a forearm over 25 % of the board": {"board_cover": 0.25},
    "default, a forearm over 40 % of the board": {"board_cover": 0.4},
    "default, head off-centre": {"aim_offset_mm": (120.0, -80.0)},
    "default, hard cast shadows from the side": {"shadows": True},
}
RIGHT = ("cameras.json", "no cameras.json", "JPEG q75, no cameras.json")
HEADING = "## Camera model"


def _jpeg(img: np.ndarray, quality: int) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(img[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1]


def _changed(data: dict, *, focal: float = 1.0, no_dist: bool = False) -> dict:
    out = copy.deepcopy(data)
    for cam in out["cameras"].values():
        cam["K"][0][0] *= focal
        cam["K"][1][1] *= focal
        if no_dist:
            cam["dist"] = [0.0] * 5
    return out


def _rms(images: dict, cameras, board, *, undistort: bool = True) -> list[float]:
    """RMS px per view; NaN for both when a board is unusable (too few corners: refused before this check)."""
    try:
        if undistort:
            images, cameras, _ = undistorted_photos(images, cameras, board)
        return [b.summary()["reprojection_rms_px"] for b in calibrate_pair(images, board, cameras).values()]
    except InputError:
        return [float("nan")] * len(images)


def measure(lens: str, seed: int) -> dict:
    """{camera model: [RMS px per view]} for one seed through one lens of LENSES."""
    with tempfile.TemporaryDirectory() as tmp:
        s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                          export_formats=("obj",), photos=replace(PhotoSettings(), **LENSES[lens]))
        subject, _ = make_subject(Path(tmp), "camera", seed, s)
        board = load_truth(subject)["board"]
        imgs = {v: iio.imread(subject / "photos" / f"{v}.png")[..., :3] for v in ("front", "side")}
        stated = json.loads((subject / "photos" / "cameras.json").read_text())
        out = {RIGHT[0]: _rms(imgs, stated, board), RIGHT[1]: _rms(imgs, None, board),
               RIGHT[2]: _rms({v: _jpeg(i, 75) for v, i in imgs.items()}, None, board),
               "cameras.json, focal lengths 10 % long": _rms(imgs, _changed(stated, focal=1.1), board)}
        if LENSES[lens].get("lens_k1"):
            out["cameras.json without its distortion"] = _rms(imgs, _changed(stated, no_dist=True), board)
            out["no cameras.json, k1 held at 0"] = _rms(imgs, None, board, undistort=False)
    return out


def table(rows: dict, seeds: list[int]) -> str:
    """The doc section's body from rows {(lens, model): [RMS px]}."""
    right = [x for (_, m), xs in rows.items() if m in RIGHT for x in xs if np.isfinite(x)]
    lines = [f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_camera_model_study.py --seeds "
             f"{seeds[0]}-{seeds[-1]}` (see its docstring): the board's corners, RMS px off each photo's camera "
             f"model, front and side photos of seeds {seeds[0]}-{seeds[-1]}; `fitting.photo.checks.check_board` "
             f"refuses a photo over {MAX_BOARD_RMS_PX:g} px.\n",
             "| photos | camera model | views | RMS px: min / median / max | refused |", "|---|---|---|---|---|"]
    for (lens, model), xs in rows.items():
        a = np.asarray(xs)
        gone = int((~np.isfinite(a)).sum())
        a = a[np.isfinite(a)]
        cut = f" (+{gone} with too few corners)" if gone else ""
        lines.append(f"| {lens} | {model} | {len(a)}{cut} | {a.min():.2f} / {np.median(a):.2f} / {a.max():.2f} | "
                     f"{int((a > MAX_BOARD_RMS_PX).sum())} |")
    a = np.asarray(right)
    lines.append(f"\nRight camera models: {len(a)} views, {a.min():.2f}-{a.max():.2f} px, none refused "
                 f"({int((a > MAX_BOARD_RMS_PX).sum())}).\n")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--doc", type=Path, help="write the table as this document's section " + HEADING)
    a = ap.parse_args(argv)
    seeds = seed_list(a.seeds)
    rows: dict = defaultdict(list)
    for lens in LENSES:
        for seed in seeds:
            for model, xs in measure(lens, seed).items():
                rows[(lens, model)] += xs
                print(f"{lens} | seed {seed} | {model}: {' '.join(f'{x:.3f}' for x in xs)} px", flush=True)
    body = table(rows, seeds)
    print(body)
    if a.doc:
        # the hand-written subsections (the wrong models' fits) stay
        replace_section(a.doc, HEADING, body + subsections(a.doc, HEADING))
    return 0


if __name__ == "__main__":
    sys.exit(main())
