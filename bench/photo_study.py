"""Robustness study of the photo fit: error against noise, blur, lighting, line width,
resolution (camera distance) and a side camera off 90 degrees.  Writes docs/photo_study.md
(a table) and docs/photo_labels_{front,side}.png, docs/photo_texture.png (pictures).

    .venv/bin/python bench/photo_study.py [--quick]
    .venv/bin/python bench/photo_study.py --formats [--seeds 1-12]

``--formats`` instead photographs each seed once and fits the same photos written as PNG,
JPEG quality 90 and JPEG quality 75 (the synthetic subject's own writer, 4:2:0 chroma, as
``headforge synth --photo-format jpg``); it replaces the "File formats" section of
docs/photo_study.md and leaves the rest.  Each fit runs as the product runs it (its checks,
and its second paint after a refusal); its rows carry the fit's confidence figures
(fitting.photo.evidence) and the verdict; a refused fit is fitted again with the last
check's bounds lifted and measured against the truth.

Every variant is the same synthetic person (seed 1) photographed under one change from the
defaults of ``synth.photos.PhotoSettings``; then other people (seeds 2..6, on which
the labelling rules were tuned, and seeds 7..12, out of sample) at the defaults, and seeds
1..6 once more without the outline (``outline_weight=0``: no outline term, no outline pose
refit) for comparison.  Takes ~6-15 s per row.
"""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]     # the project first: tests/pipeline is no package
from _seeds import seed_list  # noqa: E402


@contextlib.contextmanager
def _patched(light_dir=None, side_yaw_deg=0.0, front_yaw_deg=0.0, light_kw=None):
    """Force the key light's direction (and any other field of synth.shading.Light named in
    ``light_kw``, e.g. ambient), or turn the side or front camera about the vertical."""
    from synth import photos

    old_light, old_views = photos.Light, dict(photos.VIEWS)
    if light_dir is not None or light_kw:
        force = dict(light_kw or {})
        if light_dir is not None:
            force["direction"] = tuple(np.asarray(light_dir, float) / np.linalg.norm(light_dir))
        photos.Light = lambda **kw: old_light(**{**kw, **force})
    if side_yaw_deg:
        a = np.radians(side_yaw_deg)
        photos.VIEWS["side"] = np.array([np.cos(a), 0.0, np.sin(a)])      # + towards the front
    if front_yaw_deg:
        a = np.radians(front_yaw_deg)
        photos.VIEWS["front"] = np.array([np.sin(a), 0.0, np.cos(a)])     # + towards the side camera
    try:
        yield
    finally:
        photos.Light = old_light
        photos.VIEWS.update(old_views)


VARIANTS = [
    ("defaults", {}, {}),
    ("noise sigma 6", {"noise_sigma": (6.0, 6.0)}, {}),
    ("noise sigma 12", {"noise_sigma": (12.0, 12.0)}, {}),
    ("blur sigma 1.5 px", {"blur_sigma": (1.5, 1.5)}, {}),
    ("blur sigma 2.5 px", {"blur_sigma": (2.5, 2.5)}, {}),
    ("lines 1.5 px", {"line_px": 1.5}, {}),
    ("lines 4 px", {"line_px": 4.0}, {}),
    ("light from the side (az 85, el 15)", {}, {"light_dir": (0.996, 0.26, 0.087)}),
    ("light from above (el 70)", {}, {"light_dir": (0.0, 0.94, 0.34)}),
    ("1000 x 750 px (camera 2x farther)", {"size": (1000, 750)}, {}),
    ("3000 x 2250 px (camera 1.5x nearer)", {"size": (3000, 2250)}, {}),
    ("side camera at 80 deg", {}, {"side_yaw_deg": 10.0}),
    ("side camera at 100 deg", {}, {"side_yaw_deg": -10.0}),
]


def photo_row(tmp: Path, name: str, seed: int, photo_kw: dict, patch_kw: dict, fit_kw: dict | None = None):
    import imageio.v3 as iio

    from fitting.photo.fit_photos import default_unlabelled, fit_neutral_to_photos
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head
    from helpers.photo_truth import label_accuracy, load_truth, shape_errors
    from synth.photos import PhotoSettings
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",), photos=replace(PhotoSettings(), **photo_kw))
    with _patched(**patch_kw):
        subject, _ = make_subject(tmp, f"s{abs(hash(name)) % 10**8}_{seed}", seed, s)
    scene, fps = load_generic_head()
    truth = load_truth(subject)
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    t = time.perf_counter()
    try:
        res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                    subject / "photos" / "cameras.json", **(fit_kw or {}))
    except InputError as e:
        return {"variant": name, "seed": seed, "error": str(e)}, None, None
    sec = time.perf_counter() - t
    face = truth["scene"].node("Face")
    ears = default_unlabelled(face.triangles(), len(face.points))[truth["nodes"]]
    row = {"variant": name, "seed": seed, "seconds": sec,
           "board_rms_px": res.metrics["board_reprojection_rms_px"], **shape_errors(res, truth, subject / "truth")}
    for v in ("front", "side"):
        a = label_accuracy(res.labels[v], res.junctions[v], truth, v, exclude=ears)
        row[f"{v}_correct"] = a["correct_share"]
        row[f"{v}_coverage"] = a["resolvable_labelled_share"]
        row[f"{v}_outline_px"] = res.metrics["outline_px"][v]["median"]
    row["outline_refit"] = res.metrics["initial_pose"].get("outline_refit", False)
    return row, res, (imgs, truth)


def _pictures(res, imgs, truth, out: Path) -> None:
    """Labelled junctions on both photos (green: right, red: wrong, grey: unlabelled) and
    the photo texture."""
    import cv2
    import imageio.v3 as iio
    from scipy.spatial import cKDTree

    from helpers.photo_truth import visible_nodes

    for v, img in imgs.items():
        tuv, tvis = visible_nodes(truth, v)
        idx = np.flatnonzero(tvis)
        P, lab = res.junctions[v], res.labels[v]
        _, n = cKDTree(tuv[tvis]).query(P)
        pic = img.copy()
        for j, p in enumerate(P):
            c = (150, 150, 150) if lab[j] < 0 else ((0, 220, 0) if tvis[lab[j]] and idx[n[j]] == lab[j] else (255, 0, 0))
            cv2.circle(pic, (int(round(p[0])), int(round(p[1]))), 3, c, -1, cv2.LINE_AA)
        ys, xs = np.nonzero(res.paint[v])
        pad = 40
        crop = pic[max(0, ys.min() - pad):ys.max() + pad, max(0, xs.min() - pad):xs.max() + pad]
        iio.imwrite(out / f"photo_labels_{v}.png", crop)
    iio.imwrite(out / "photo_texture.png", res.texture)
    iio.imwrite(out / "photo_texture_face.png", face_crop(res.scene.node("Face"), res.texture))


def face_crop(face, tex: np.ndarray) -> np.ndarray:
    """The face island of a texture (the generic 'face' region's texture coordinates)."""
    from headmodel.generic import generic_regions

    sel = generic_regions()["face"][face.face_index]
    idx = face.tex_index if face.tex_index is not None else face.face_index
    uv = face.tex_points[idx[sel]]
    s = tex.shape[0]
    x0, x1 = int(uv[:, 0].min() * s) - 8, int(uv[:, 0].max() * s) + 8
    y0, y1 = int((1 - uv[:, 1].max()) * s) - 8, int((1 - uv[:, 1].min()) * s) + 8
    return tex[max(0, y0):y1, max(0, x0):x1]


def _px(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def _table(rows) -> str:
    head = ("| variant | seed | board rms px | labels right front / side | coverage front / side | "
            "face fit->truth median / p95 mm | feature points median mm | outline px front / side | s |\n"
            "|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['variant']} | {r['seed']} | refused: {r['error']} | | | | | | |")
            continue
        lines.append(f"| {r['variant']} | {r['seed']} | {r['board_rms_px']:.2f} | {r['front_correct']:.3f} / "
                     f"{r['side_correct']:.3f} | {r['front_coverage']:.2f} / {r['side_coverage']:.2f} | "
                     f"{r['face_fit_to_truth_mm_median']:.2f} / {r['face_fit_to_truth_mm_p95']:.2f} | "
                     f"{r['feature_point_error_mm_median']:.2f} | {_px(r['front_outline_px'])} / "
                     f"{_px(r['side_outline_px'])}{' (refit)' if r['outline_refit'] else ''} | {r['seconds']:.1f} |")
    return head + "\n".join(lines) + "\n"


FORMATS = (("PNG", "png", 0), ("JPEG q90 4:2:0", "jpg", 90), ("JPEG q75 4:2:0", "jpg", 75),
           ("JPEG q90 4:2:2", "jpg422", 90))
_SECTION = "## File formats"


@contextlib.contextmanager
def _refusal_lifted():
    """The fit's last check (checks.check_confidence) with its bounds lifted, so a fit it
    would refuse is measured too; the choice of start still uses the bounds.  Replaced where
    the fit looks it up (fitting.photo.fit_photos imports it by name)."""
    from fitting.photo import checks, fit_photos

    old = checks.check_confidence
    fit_photos.check_confidence = lambda off, sq, names: old(off, sq, names, {v: np.inf for v in off}, np.inf)
    try:
        yield
    finally:
        fit_photos.check_confidence = old


def fit_row(name: str, seed: int, subject: Path, imgs: dict, truth: dict, ext: str = "png") -> dict:
    """One fit of ``imgs`` {'front', 'side'} (H, W, 3) uint8 of ``subject``: a study row.
    The fit runs as the product runs it (its checks, and its second paint after a refusal:
    fitting.photo.fit_photos); a refused fit is run once more with its last check's bounds
    lifted, so that its truth errors are in the row too."""
    from fitting.photo.fit_photos import fit_neutral_to_photos
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head
    from helpers.photo_truth import shape_errors

    scene, fps = load_generic_head()

    def fit():
        return fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                     subject / "photos" / "cameras.json", texture=False,
                                     paths=(f"front.{ext}", f"side.{ext}"))

    t = time.perf_counter()
    refused = None
    try:
        try:
            res = fit()
        except InputError as e:
            refused = str(e)
            with _refusal_lifted():
                res = fit()
    except InputError as e:
        return {"variant": name, "seed": seed, "error": str(e)}
    row = {"variant": name, "seed": seed, "seconds": time.perf_counter() - t,
           **shape_errors(res, truth, subject / "truth")}
    c = res.metrics["confidence"]
    row.update({f"off_paint_{v}": d["share"] for v, d in c["off_paint"].items()})
    row["squeezed"] = c["squeezed"]["share"]
    # where the fit put the eyes, mouth and nose against the front photo's landmarks
    row["face_features"] = res.metrics.get("face_features")
    row["start_covers"] = res.metrics["initial_pose"].get("start_covers")
    row["paint_retried"] = "grid_paint_retried" in res.metrics
    row.update({"headroom": c["headroom"]} if refused is None else {"refused": refused})
    return row


def _chroma_factors(path: Path) -> tuple[int, int]:
    """(horizontal, vertical) factor by which the JPEG at ``path`` stores its chroma at lower
    resolution: (2, 2) is 4:2:0, (2, 1) is 4:2:2."""
    from PIL import Image

    with Image.open(path) as im:
        (h0, v0), (h1, v1) = im.layer[0][1:3], im.layer[1][1:3]
    return h0 // h1, v0 // v1


def _write_422(path: Path, img: np.ndarray, quality: int) -> Path:
    """``img`` (H, W, 3) uint8 as a JPEG with 4:2:2 chroma (half resolution across only, as
    many video cameras and some phones store it)."""
    from PIL import Image

    path = path.with_suffix(".jpg")
    Image.fromarray(img).save(path, format="JPEG", quality=quality, subsampling=1)
    return path


def format_study(seeds) -> list[dict]:
    """Rows of the file-format study: every seed photographed once, fitted per format."""
    import imageio.v3 as iio

    from helpers.photo_truth import load_truth
    from synth.files import write_image
    from synth.subject import SynthSettings, make_subject

    rows = []
    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",))
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            subject, _ = make_subject(Path(tmp), f"synth_{seed:04d}", seed, s)
            truth = load_truth(subject)
            png = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
            for name, fmt, q in FORMATS:
                imgs = png
                if fmt in ("jpg", "jpg422"):
                    write = (lambda p, im: write_image(p, im, "jpg", q)) if fmt == "jpg" else \
                        (lambda p, im: _write_422(p, im, q))
                    paths = {v: write(Path(tmp) / f"{v}_{fmt}_q{q}", png[v]) for v in png}
                    want = (2, 2) if fmt == "jpg" else (2, 1)
                    if not all(_chroma_factors(p) == want for p in paths.values()):
                        raise RuntimeError(f"the JPEG files do not store chroma as {name} says")
                    imgs = {v: iio.imread(p) for v, p in paths.items()}
                row = fit_row(name, seed, subject, imgs, truth, fmt[:3])
                # 0 light .. 1 dark (synth.photos draws it per person)
                row["skin_tone"] = json.loads((subject / "truth" / "cameras.json").read_text())["appearance"]["skin_tone"]
                rows.append(row)
                print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}),
                      flush=True)
    return rows


def _format_summary(rows) -> str:
    head = ("| photos | accepted | face fit->truth median mm: median / worst over accepted | "
            "face p95 mm: median / worst | feature points median mm: worst accepted | refusals |\n"
            "|---|---|---|---|---|---|\n")
    lines = []
    for name, _, _ in FORMATS:
        rs = [r for r in rows if r["variant"] == name]
        ok = [r for r in rs if "error" not in r and "refused" not in r]
        med = np.array([r["face_fit_to_truth_mm_median"] for r in ok])
        p95 = np.array([r["face_fit_to_truth_mm_p95"] for r in ok])
        fp = max((r["feature_point_error_mm_median"] for r in ok), default=None)
        fails = "; ".join(f"seed {r['seed']}: {r.get('error') or r['refused']}" for r in rs if r not in ok) or "-"
        stat = (lambda a: f"{np.median(a):.2f} / {a.max():.2f}" if len(a) else "-")
        lines.append(f"| {name} | {len(ok)} / {len(rs)} | {stat(med)} | {stat(p95)} | {_px(fp)} | {fails} |")
    return head + "\n".join(lines) + "\n"


def _verdict(r) -> str:
    if "refused" in r:
        return "refused"
    return f"accepted (headroom {r['headroom']:.2f}" + (", along the second paint)" if r.get("paint_retried") else ")")


def _format_table(rows) -> str:
    head = ("| photos | seed | skin tone (0 light, 1 dark) | face fit->truth median / p95 mm | "
            "feature points median mm | lines off paint front / side | lines squeezed | judged | s |\n"
            "|---|---|---|---|---|---|---|---|---|\n")
    lines = [f"| {r['variant']} | {r['seed']} | {r['skin_tone']:.2f} | refused: {r['error']} | | | | | |"
             if "error" in r else f"| {r['variant']} | {r['seed']} | {r['skin_tone']:.2f} | {r['face_fit_to_truth_mm_median']:.2f} / "
             f"{r['face_fit_to_truth_mm_p95']:.2f} | {r['feature_point_error_mm_median']:.2f} | "
             f"{r['off_paint_front']:.3f} / {r['off_paint_side']:.3f} | {r['squeezed']:.4f} | {_verdict(r)} | "
             f"{r['seconds']:.1f} |"
             for r in sorted(rows, key=lambda r: ([n for n, _, _ in FORMATS].index(r["variant"]), r["seed"]))]
    return head + "\n".join(lines) + "\n"


def write_format_section(rows, seeds, doc: Path) -> None:
    """Replace (or append) the file-format section of ``doc``: its heading, paragraph and tables
    are made again; the prose after its last table (notes on runs, written by hand) and the
    sections after it are kept."""
    text = doc.read_text() if doc.exists() else "# Photo fit: robustness study\n"
    before, _, rest = text.partition(_SECTION)
    before = before.rstrip() + "\n\n"
    nxt = rest.find("\n## ")
    old, after = (rest[:nxt], rest[nxt:]) if nxt >= 0 else (rest, "")
    lines = old.split("\n")
    last_row = max((i for i, line in enumerate(lines) if line.startswith("|")), default=len(lines) - 1)
    notes = "\n".join(lines[last_row + 1:]).strip("\n")
    after = ("\n" + notes + "\n" if notes else "") + after
    section = (f"{_SECTION}\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_study.py --formats "
               f"--seeds {seeds[0]}-{seeds[-1]}`: each synthetic person (default photo settings) is photographed "
               "once, and the same photos are fitted as PNG and as JPEG written by the subject's own writer "
               "(`synth.files.write_image`, what `headforge synth --photo-format jpg` writes; the study checks "
               "that the files store chroma at half resolution both ways, 4:2:0).  Lines off paint: share of the "
               "fitted grid's lines next to labels whose projection lies over 3 px off the photo's painted lines; "
               "lines squeezed: share of the fitted grid's chains under 0.6 of the generic head's "
               "(`fitting.photo.evidence`); judged: as the product judges, by its checks (`fitting.photo.checks`, "
               "`check_confidence`'s bounds MAX_OFF_PAINT and MAX_SQUEEZED), a fit refused along one paint "
               "fitted again along the other; a refused fit's figures are its fit with `check_confidence`'s "
               "bounds lifted (not the choice of start).\n\n"
               + _format_summary(rows) + "\n" + _format_table(rows))
    doc.write_text(before + section + after)


def main(argv) -> int:
    if "--formats" in argv:
        seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else list(range(1, 13))
        rows = format_study(seeds)
        write_format_section(rows, seeds, ROOT / "docs" / "photo_study.md")
        return 0
    quick = "--quick" in argv
    rows = []
    docs = ROOT / "docs"
    with tempfile.TemporaryDirectory() as tmp:
        variants = VARIANTS[:3] if quick else VARIANTS
        for name, pk, xk in variants:
            row, res, extra = photo_row(Path(tmp), name, 1, pk, xk)
            rows.append(row)
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
            if name == "defaults" and res is not None:
                _pictures(res, *extra, docs)
        runs = [("defaults", seed, None) for seed in (2, 3, 4, 5, 6)]
        runs += [("defaults (out of sample)", seed, None) for seed in (7, 8, 9, 10, 11, 12)]
        runs += [("defaults, no outline", seed, {"outline_weight": 0.0}) for seed in (1, 2, 3, 4, 5, 6)]
        for name, seed, fit_kw in ([] if quick else runs):
            row, _, _ = photo_row(Path(tmp), name, seed, {}, {}, fit_kw)
            rows.append(row)
            print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    doc = docs / "photo_study.md"
    # the file-format section is made by --formats; a plain run keeps it
    kept = (_SECTION + doc.read_text().split(_SECTION, 1)[1]) if doc.exists() and _SECTION in doc.read_text() else ""
    doc.write_text(
        "# Photo fit: robustness study\n\nMade by `bench/photo_study.py` (see its docstring). "
        "Labels right: share of labelled junctions whose label is the grid node projecting nearest to them (of the nodes whose paint can show: facing the camera, at most 3 mm behind the first surface); "
        "coverage: share of the visible, resolvable (>= 6 px apart), non-ear grid nodes labelled correctly; "
        "distances in the truth frame (fitted board frame mapped by the true board pose); "
        "outline px: median distance from the fitted Face's occluding contour to the head's outline in the photo "
        "(contour vertices away from ears, hair and the neck's cut; '(refit)': the initial pose was redone from the "
        "outline).\n\n" + _table(rows) + ("\n" + kept if kept else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
