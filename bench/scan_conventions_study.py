"""Corpus study of the scan frame search (issue 16): scans in many conventions, found or not.

    .venv/bin/python bench/scan_conventions_study.py [--count 40] [--ict 20] [--fit] [--out docs]
    .venv/bin/python bench/scan_conventions_study.py --rows-from run.log    (tabulate a log)

Corpus: (a) synthetic heads (the generic head smoothly deformed, tests/helpers/fit_subjects's
recipe, seeds 0..), (b) ICT-FaceKit identities 0..19 (CORPORA/ict-facekit: the
neutral plus identity mode k at +-2 sigma, head and neck), each range-scanned
(bench/_synthetic_scan: 1-4 orthographic views - front only, ear to ear, around -
noise 0.2 mm), in 30 % of them with a floor disc and floaters added, and then written in a
random convention: one of the 24 axis frames turned by up to 20 degrees more, a unit drawn
from mm / cm / m / in, a shift, a point cloud with or without normals; (c) the real scans in CORPORA/real-scans (no truth: frame checked
against the README's stated convention).  For each scan ``fitting.scan.frame.upright_scan``
runs with units "auto"; success: rotation within 20 degrees of the truth and the unit
right.  With --fit each scan is also fitted to the end (fit_neutral_to_scan, then
fitting.scan.confidence): accepted or refused, face scan-to-fit median and, against the
truth mesh taken through the fit's scan_to_model, the face's fit -> truth median.
Writes OUT/scan_conventions.json and OUT/scan_conventions_table.md.  CORPORA: --corpora, else
$HEADFORGE_CORPORA (the optional corpora's folder, see tests/helpers/corpora.py); without it (b) and
(c) are left out.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

CORPORA = Path(os.environ.get("HEADFORGE_CORPORA", ROOT / "no-corpora"))
UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}


def _angle(R1, R2) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R1.T @ R2) - 1) / 2, -1, 1))))


def _random_frame(rng):
    from scipy.spatial.transform import Rotation

    from fitting.scan.orientation import axis_frames

    R = axis_frames()[rng.integers(24)]
    tilt = Rotation.from_rotvec(rng.normal(size=3) / np.sqrt(3) * np.radians(rng.uniform(0, 20))).as_matrix()
    return R @ tilt


def _ict_meshes(n):
    if not (CORPORA / "ict-facekit" / "ict_skin.npz").is_file():
        print(f"no {CORPORA / 'ict-facekit'}: the ICT-FaceKit identities are left out", file=sys.stderr)
        return
    data = np.load(CORPORA / "ict-facekit" / "ict_skin.npz")
    V0 = data["neutral"].astype(float) * 10.0
    Q = data["polygons"]
    tri = np.vstack([Q[:, [0, 1, 2]], Q[Q[:, 3] >= 0][:, [0, 2, 3]]]).astype(np.int64)
    for k in range(n):
        sign = 2.0 if k % 2 == 0 else -2.0
        yield f"ict{k:02d}", V0 + sign * data["identity_modes"][k].astype(float) * 10.0, tri


def _synthetic_meshes(n):
    from _synthetic_scan import smooth_deformation

    from headmodel.generic import load_generic_head

    scene, _ = load_generic_head()
    V0, F = scene.world_points("Face"), scene.node("Face").triangles()
    for k in range(n):
        yield f"synth{k:02d}", smooth_deformation(V0, seed=k, amplitude_mm=3.0), F


def _body_below_the_head():
    """(V (n, 3) mm, F (m, 3)): MakeHuman's body (the vendored CC0 base mesh) below the generic
    head's neck cut, in the generic head's frame, down to mid-chest and without the arms: a bust."""
    from headmodel.generic_build.head_cut import cut_head, neck_loop
    from headmodel.generic_build.mhobj import joint_position, read_base_obj
    from headmodel.resources import makehuman_dir

    base = read_base_obj(makehuman_dir() / "3dobjs" / "base.obj")
    V = 100.0 * (base.vertices - joint_position(base, "head"))   # dm -> mm, 7.1 at the origin
    body = np.setdiff1d(base.group_faces("body"), cut_head(base, neck_loop(base)))
    Q = base.faces[body]
    keep = (V[Q][:, :, 1].min(axis=1) > -300.0) & (np.abs(V[Q][:, :, 0]).max(axis=1) < 230.0)
    Q = Q[keep]
    T = np.vstack([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])
    used, T = np.unique(T, return_inverse=True)
    return V[used], T.reshape(-1, 3).astype(np.int64)


def _bust_meshes(n):
    """Synthetic busts: the generic head's Face on MakeHuman's shoulders and chest, deformed
    together (seeds 100.. so they are other people than the synth heads)."""
    from _synthetic_scan import smooth_deformation

    from headmodel.generic import load_generic_head

    scene, _ = load_generic_head()
    Vf, Ff = scene.world_points("Face"), scene.node("Face").triangles()
    Vb, Fb = _body_below_the_head()
    V0, F = np.vstack([Vf, Vb]), np.vstack([Ff, Fb + len(Vf)])
    for k in range(n):
        yield f"bust{k:02d}", smooth_deformation(V0, seed=100 + k, amplitude_mm=3.0), F


def _scan_of(V, F, rng):
    from _synthetic_scan import range_scan

    views = [(-70, 0, 70), (-90, -30, 30, 90), (0,), (-60, 0, 60, 180)][rng.integers(4)]
    P, N, _, _ = range_scan(V, F, n_points=60000, yaw_spread_deg=views, seed=int(rng.integers(1 << 30)))
    return P, N, views


def _fit_row(scan, truth, scene, fps) -> dict:
    """Fit to the end: accepted or refused (fitting.scan.confidence), face scan-to-fit median and,
    with truth (V (n, 3) mm, F, model -> file (4, 4)), the face's fit -> truth median (mm)."""
    from fitting.scan.confidence import check_confidence
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from fitting.rigid import transform_points
    from headmodel.errors import InputError
    from headmodel.generic import generic_regions
    from headmodel.surface_distance import point_to_surface

    face = generic_regions()["face"]
    t = time.perf_counter()
    try:
        res = fit_neutral_to_scan(scene, fps, scan, face_mask=face)
        conf = check_confidence(res.metrics)
    except InputError as e:
        return {"fit": "refused", "fit_reason": str(e)[:200], "fit_seconds": round(time.perf_counter() - t, 1)}
    row = {"fit": "accepted", "confidence": conf["confidence"],
           "scan_to_fit_median_mm": round(res.metrics["scan_to_fit_mm"]["median"], 3),
           "fit_seconds": round(time.perf_counter() - t, 1)}
    if truth is not None:
        V, F, model_to_file = truth
        Vt = transform_points(res.scan_to_model @ model_to_file, V)
        d = point_to_surface(res.scene.world_points("Face")[face], Vt, F)[0]
        row["face_fit_to_truth_median_mm"] = round(float(np.median(d)), 3)
        row["face_fit_to_truth_p95_mm"] = round(float(np.percentile(d, 95)), 3)
    return row


def _extras(P, N, rng):
    """A floor or turntable disc under the neck (r 300 mm, 30 mm below) and 40 floaters up
    to 400 mm from the head, added to a scan P, N (model mm); returns P, N, what was added."""
    lo = P.min(axis=0)
    c = P.mean(axis=0)
    m = 6000
    r, a = 300.0 * np.sqrt(rng.random(m)), rng.uniform(0, 2 * np.pi, m)
    floor = np.c_[c[0] + r * np.cos(a), np.full(m, lo[1] - 30.0), c[2] + r * np.sin(a)]
    floaters = c + rng.uniform(-400, 400, (40, 3))
    Nf = np.r_[np.tile([0.0, 1.0, 0.0], (m, 1)), rng.normal(size=(40, 3))]
    Nf /= np.linalg.norm(Nf, axis=1, keepdims=True)
    return np.vstack([P, floor, floaters]), np.vstack([N, Nf]), "floor + floaters"


def study(count: int, ict: int, seed: int = 0, fit: bool = False, busts: int = 0) -> list[dict]:
    from fitting.scan.cleaning import ScanCloud, load_scan
    from fitting.scan.frame import upright_scan
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    rng = np.random.default_rng(seed)
    rows = []
    synth, icts = list(_synthetic_meshes(count)), list(_ict_meshes(ict))
    # interleaved, so a study stopped early (--rows-from) still holds both kinds
    meshes = [m for group in itertools.zip_longest(synth, icts, _bust_meshes(busts)) for m in group if m is not None]
    for name, V, F in meshes:
        P, N, views = _scan_of(V, F, rng)
        extra = "none"
        if rng.random() < 0.3:
            P, N, extra = _extras(P, N, rng)
        R = _random_frame(rng)
        unit = list(UNITS)[rng.integers(len(UNITS))]
        normals = bool(rng.random() < 0.5)
        shift = rng.uniform(-300, 300, 3)
        Pf = (P @ R.T + shift) / UNITS[unit]
        scan = ScanCloud(Pf, (N @ R.T) if normals else None, None, None, None, 1.0, "auto")
        rows.append(_run(name, scan, R, unit, scene, fps, upright_scan, InputError,
                         {"views_deg": list(views), "normals": normals, "kind": name.rstrip("0123456789"),
                          "extras": extra}))
        if fit:
            M = np.eye(4)
            M[:3, :3], M[:3, 3] = R / UNITS[unit], shift / UNITS[unit]
            rows[-1].update(_fit_row(scan, (V, F, M), scene, fps))
        print(json.dumps(rows[-1]), flush=True)
    real = CORPORA / "real-scans"
    for f, unit in (("lee_perry_smith_head.obj", "m"), ("demosthenes_bust.obj", None)):
        if (real / f).is_file():
            scan = load_scan(real / f, "auto")
            rows.append(_run(f, scan, np.eye(3), unit, scene, fps, upright_scan, InputError,
                             {"kind": "real", "views_deg": [], "normals": False}))
            if fit:
                rows[-1].update(_fit_row(scan, None, scene, fps))
            print(json.dumps(rows[-1]), flush=True)
    return rows


def _run(name, scan, R_true, unit, scene, fps, upright_scan, InputError, extra) -> dict:
    t = time.perf_counter()
    row = {"scan": name, "true_unit": unit, **extra}
    try:
        up = upright_scan(scan, scene, fps)
    except InputError as e:
        return {**row, "refused": str(e), "seconds": round(time.perf_counter() - t, 2)}
    o = up.orientation
    err = _angle(o.rotation, R_true)
    ok_unit = unit is None or o.unit == unit
    return {**row, "frame": o.frame, "unit": o.unit, "rotation_error_deg": round(err, 1),
            "score": round(o.score, 3), "margin": round(o.margin, 3), "head_size": round(up.head_size, 3),
            "found": bool(err < 20.0 and ok_unit), "seconds": round(time.perf_counter() - t, 2)}


def _by_convention(rows) -> str:
    """Success per convention: the unit written, normals or not, the view set, the up axis."""
    def up_axis(r):
        return r["frame"].split(",")[0] if "frame" in r and r.get("found") else "not found"

    keys = (("unit written", lambda r: r.get("true_unit") or "none"),
            ("normals in file", lambda r: "yes" if r.get("normals") else "no"),
            ("views (deg)", lambda r: " ".join(map(str, r.get("views_deg") or [])) or "real scan"),
            ("up axis found", up_axis), ("extras", lambda r: r.get("extras", "none")))
    out = ["| convention | value | scans | frame and unit found | fits accepted | face fit-to-truth median (mm) |",
           "|---|---|---|---|---|---|"]
    for title, key in keys:
        for v in sorted({key(r) for r in rows}):
            rs = [r for r in rows if key(r) == v]
            e = [r["face_fit_to_truth_median_mm"] for r in rs if "face_fit_to_truth_median_mm" in r]
            acc = sum(r.get("fit") == "accepted" for r in rs) if any("fit" in r for r in rs) else "-"
            out.append(f"| {title} | {v} | {len(rs)} | {sum(bool(r.get('found')) for r in rs)} | {acc} | "
                       f"{np.median(e) if e else float('nan'):.3f} |")
    return "\n".join(out)


def write(rows, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "scan_conventions.json").write_text(json.dumps(rows, indent=1))
    lines = ["| corpus | scans | frame and unit found | refused | wrong (accepted) | median rotation error (deg) | median s |",
             "|---|---|---|---|---|---|---|"]
    fits = ["", "| corpus | scans | fits accepted | refused | accepted with face error > 2 mm | face scan-to-fit median (mm) | "
            "face fit-to-truth median (mm) | worst accepted fit-to-truth median (mm) | median seconds |",
            "|---|---|---|---|---|---|---|---|---|"]
    for kind in sorted({r["kind"] for r in rows}):
        rs = [r for r in rows if r["kind"] == kind]
        found = [r for r in rs if r.get("found")]
        refused = [r for r in rs if "refused" in r]
        wrong = [r for r in rs if "refused" not in r and not r.get("found")]
        errs = [r["rotation_error_deg"] for r in found]
        secs = [r["seconds"] for r in rs]
        lines.append(f"| {kind} | {len(rs)} | {len(found)} | {len(refused)} | {len(wrong)} | "
                     f"{np.median(errs) if errs else float('nan'):.1f} | {np.median(secs):.1f} |")
        if any("fit" in r for r in rs):
            acc = [r for r in rs if r.get("fit") == "accepted"]
            e = [r["face_fit_to_truth_median_mm"] for r in acc if "face_fit_to_truth_median_mm" in r]
            s2f = [r["scan_to_fit_median_mm"] for r in acc]
            fits.append(f"| {kind} | {len(rs)} | {len(acc)} | {len(rs) - len(acc)} | "
                        f"{sum(x > 2.0 for x in e)} | {np.median(s2f) if s2f else float('nan'):.3f} | "
                        f"{np.median(e) if e else float('nan'):.3f} | {max(e) if e else float('nan'):.3f} | "
                        f"{np.median([r['fit_seconds'] for r in rs]):.0f} |")
    if len(fits) > 3:
        lines += fits
    lines += ["", _by_convention(rows)]
    (out / "scan_conventions_table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--ict", type=int, default=20)
    ap.add_argument("--busts", type=int, default=10, help="synthetic busts (MakeHuman shoulders and chest)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--fit", action="store_true", help="also fit each scan to the end (slow)")
    ap.add_argument("--corpora", type=Path, help="the optional corpora folder (real-scans/, ict-facekit/)")
    ap.add_argument("--rows-from", type=Path, help="tabulate the JSON rows of an earlier run's log instead")
    a = ap.parse_args()
    CORPORA = a.corpora or CORPORA
    if a.rows_from:
        rows = [json.loads(x) for x in a.rows_from.read_text().splitlines() if x.startswith("{")]
    else:
        rows = study(a.count, a.ict, fit=a.fit, busts=a.busts)
    write(rows, a.out)
