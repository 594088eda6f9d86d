"""Robustness study of the range-scan fit (issue 5): error against depth noise, holes,
outliers and head pose, one scanner setting swept at a time from the defaults.

    .venv/bin/python bench/robustness_scan.py [--seeds 1 2] [--quick]

For each synthetic truth head (``synth`` identity of seed S, the same person
``headforge synth --seed S`` makes) the true neutral is re-scanned by
``synth.scanner.scan`` with ``ScannerSettings()`` except the swept field, written
and read back through the pipeline's own PLY path (``write_scan`` / ``load_scan``), and fitted
with ``fit_neutral_to_scan`` (no landmarks, the generic face region as face mask, as
``headforge fit`` does).  Sweeps: depth noise sigma; face holes; outlier fraction; max pose
(with the unit fixed to mm).

Holes are made here, not by the scanner: random spheres of ``--hole-radius`` mm (default 12),
each centred on a scan point that is still on the face region, are cut out of the scan
(every point inside goes, face or not) until the requested share of the scan's face-region
points is gone.  A scan point is on the face region when its nearest true Face vertex (true
pose undone) is a ``generic_regions()['face']`` vertex within 5 mm.

Metrics (mm), in the truth's model frame: the fit goes there through the inverse of its
``scan_to_model`` and the true pose (``evaluate(..., alignment='scan')``); face fit->truth
and truth->fit point-to-surface (median, p95) over the face region, feature-point error
median (every truth feature point), scan->fit median (all points, a 30k sample).  A fit
that raises is recorded with its message.  Writes docs/robustness_scan.{json,png,md} and
docs/robustness_failures.png (the worst fits, heat = fit->truth distance per vertex).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
SWEEPS = {   # name -> (ScannerSettings field or 'holes', levels, x label, fixed fields)
    "noise": ("noise_mm", [0.1, 0.2, 0.5, 1.0], "depth noise sigma (mm)", {}),
    "holes": ("holes", [0.0, 0.10, 0.20, 0.40], "face points cut out by holes (share)", {}),
    "outliers": ("outlier_fraction", [0.0, 0.01, 0.02, 0.05], "outlier fraction", {}),
    "pose": ("max_pose_deg", [0.0, 10.0, 20.0, 30.0], "max pose, each of yaw/pitch/roll (deg)", {"unit": "mm"}),
}
TARGETS = {"face_fit_to_truth_median": 0.3, "face_fit_to_truth_p95": 1.0, "feature_point_median": 1.5}
HEAT_MAX_MM = 3.0


def regions(V0: np.ndarray) -> dict:
    """Named face sub-regions {name: (V,) bool} of the generic Face (V0 (V, 3) mm, the
    generic's own frame: shared topology, so they index every fit and truth)."""
    from headmodel.generic import generic_regions

    r = generic_regions()
    face = r["face"]
    x, y = np.abs(V0[:, 0]), V0[:, 1]
    named = {"nose": face & r["nose"], "lips": face & r["lips"], "eyelids": face & r["eyelids"]}
    taken = named["nose"] | named["lips"] | named["eyelids"]
    named["chin"] = face & ~taken & (y < -55.0)                  # below the lower lip (8.2)
    named["sides"] = face & ~taken & ~named["chin"] & (x > 48.0)  # beyond the outer eye corners
    named["forehead"] = face & ~taken & ~named["sides"] & (y > 50.0)
    named["cheeks"] = face & ~taken & ~named["chin"] & ~named["sides"] & ~named["forehead"]
    return named


def make_truth(seed: int, g):
    """(true scene, V, F, labels, colours, {label: (3,) mm}) of synthetic person ``seed``."""
    from headmodel.feature_points import feature_point_positions
    from synth import stages
    from synth.truth import head_arrays

    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[0])   # as make_subject
    scene, _ = stages.identity(rng, g)
    V, F, labels = head_arrays(scene)
    return scene, V, F, labels, stages._vertex_colors(scene, g.base_dir), feature_point_positions(scene, g.feature_points)


def cut_holes(res, truth_face: np.ndarray, face_mask: np.ndarray, share: float, radius_mm: float, rng,
              nose: np.ndarray):
    """(keep (N,) bool over res.points, face-point share removed, nose-point share removed):
    random spheres centred on remaining face points until ``share`` of the face points are gone.
    truth_face (V, 3) true Face mm; face_mask, nose (V,) bool."""
    from scipy.spatial import cKDTree

    from fitting.rigid import invert, transform_points

    P = transform_points(invert(res.pose), res.points)           # scan unit -> true model mm
    d, j = cKDTree(truth_face).query(P)
    on_face = (d < 5.0) & face_mask[j] & ~res.is_outlier
    keep = np.ones(len(P), bool)
    on_nose = on_face & nose[j]
    if share <= 0 or not on_face.any():
        return keep, 0.0, 0.0
    tree = cKDTree(P)
    n_face = on_face.sum()
    while (n_face - (keep & on_face).sum()) / n_face < share:
        c = rng.choice(np.flatnonzero(keep & on_face))
        keep[tree.query_ball_point(P[c], radius_mm)] = False
    return keep, float((n_face - (keep & on_face).sum()) / n_face), float(1 - (keep & on_nose).sum() / max(1, on_nose.sum()))


def rotation_deg(M: np.ndarray) -> float:
    R = M[:3, :3] / np.cbrt(np.linalg.det(M[:3, :3]))
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))


def measure(fit, res, scan_mm, truth, fps, reg) -> tuple[dict, np.ndarray, np.ndarray]:
    """(metrics dict, fitted Face in the truth frame (V, 3), per-vertex fit->truth mm (V,))."""
    from fitting.rigid import invert, transform_points
    from headmodel.feature_points import feature_point_positions
    from headmodel.surface_distance import point_to_surface
    from synth.truth import head_arrays

    scene_t, Vt, Ft, fp_true = truth
    M = invert(res.pose) @ invert(fit.scan_to_model)           # fit model -> truth model mm
    Vf = transform_points(M, fit.scene.world_points("Face"))
    Ff = fit.scene.node("Face").triangles()
    face = reg["face"]
    d = point_to_surface(Vf, Vt, Ft)[0]
    back = point_to_surface(Vt[face], Vf, Ff)[0]
    fp_fit = feature_point_positions(fit.scene, fps)
    fpe = {k: float(np.linalg.norm(transform_points(M, fp_fit[k][None])[0] - p))
           for k, p in fp_true.items() if k in fp_fit}
    Vh, Fh, _ = head_arrays(fit.scene)
    sub = np.random.default_rng(0).choice(len(scan_mm), min(len(scan_mm), 30000), replace=False)
    s2f = point_to_surface(transform_points(fit.scan_to_model, scan_mm[sub] / fit_unit(fit, res)), Vh, Fh)[0]
    worst_fp = sorted(fpe, key=fpe.get)[-3:]
    m = {"face_fit_to_truth_median": float(np.median(d[face])), "face_fit_to_truth_p95": float(np.percentile(d[face], 95)),
         "face_truth_to_fit_median": float(np.median(back)), "face_truth_to_fit_p95": float(np.percentile(back, 95)),
         "face_vertex_error_median": float(np.median(np.linalg.norm(Vf - Vt, axis=1)[face])),
         "feature_point_median": float(np.median(list(fpe.values()))),
         "scan_to_fit_median": float(np.median(s2f)),
         "region_fit_to_truth_median": {k: float(np.median(d[v])) for k, v in reg.items() if k != "face" and v.any()},
         "region_fit_to_truth_p95": {k: float(np.percentile(d[v], 95)) for k, v in reg.items() if k != "face" and v.any()},
         "worst_feature_points_mm": {k: fpe[k] for k in worst_fp},
         "frame_rotation_deg": rotation_deg(M),
         "rigid_icp_correction_deg": fit.metrics.get("rigid_icp_correction_deg"),
         "face_coverage_share": fit.metrics.get("face_coverage_share"),
         "profile_features": {_feature_name(k): v.get("confidence") for k, v in
                              fit.metrics.get("feature_points_used", {}).items()},
         "similarity_scale": fit.metrics.get("similarity_scale"),
         "fit_seconds": fit.metrics.get("total_seconds")}
    return m, Vf, d


_REF = []


def profile_check(cloud, true_tip_mm: np.ndarray, generic) -> dict:
    """The fit's own first step, redone for the record (also for refused fits): where the
    profile search puts the nose tip, how far from the true one (mm) and how confident."""
    from fitting.scan import fit_scan as fs
    from fitting.scan.features import profile_features
    from fitting.scan.profile_reference import reference_profile
    from fitting.rigid import transform_points
    from fitting.scan.cleaning import clean_scan, working_cloud

    scene, fps = generic
    if not _REF:
        V0 = transform_points(scene.world_matrix("Face"), scene.node("Face").points)
        Pg, Ng = fs.surface_samples(V0, scene.node("Face").triangles())
        _REF.append(reference_profile(Pg, Ng, fs.generic_profile_positions(scene, fps)))
    work = working_cloud(clean_scan(cloud, outliers_and_normals=False), 1.5)
    try:
        pos, conf = profile_features(work.points, work.normals, _REF[0]).features["nose_tip"]
    except (ValueError, KeyError) as e:
        return {"error": str(e)}
    return {"error_mm": float(np.linalg.norm(pos - true_tip_mm)), "confidence": float(conf),
            "height_off_mm": float((pos - true_tip_mm)[1])}


def _feature_name(label: str) -> str:
    from fitting.scan.profile import MPEG4_LABELS

    return {v: k for k, v in MPEG4_LABELS.items()}.get(label, label)


def fit_unit(fit, res) -> float:
    """mm per scan unit (scan_to_model carries it; scan_mm is in mm, scan_to_model wants units)."""
    from subject.manifest import UNIT_MM

    return float(UNIT_MM[res.unit])


def run_case(seed, sweep, level, truth, g, generic, reg, args, tmp: Path) -> tuple[dict, tuple | None]:
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from fitting.scan.cleaning import load_scan
    from synth.scan_output import write_scan
    from synth.scanner import ScannerSettings, scan

    field, _, _, fixed = SWEEPS[sweep]
    kw = dict(fixed)
    if field != "holes":
        kw[field] = level
    settings = replace(ScannerSettings(), **kw)
    scene_t, V, F, labels, colors, fp_true = truth
    rng = np.random.default_rng([seed, 7])        # one scan stream per head: only the setting differs
    res = scan(V, F, settings, seed=rng, labels=labels, vertex_colors=colors)
    Vt = scene_t.world_points("Face")
    keep, cut, cut_nose = cut_holes(res, Vt, reg["face"], level if field == "holes" else 0.0, args.hole_radius,
                                    rng, reg["nose"])
    for name in ("points", "colors", "normals", "hit_triangle", "is_outlier", "grid_index", "sensor"):
        a = getattr(res, name)
        if a is not None and len(a) == len(keep):
            setattr(res, name, a[keep])
    rec = {"seed": seed, "sweep": sweep, "level": level, "setting": field, "scanner": {**asdict(settings)},
           "unit": res.unit, "scan_points": int(len(res.points)), "scan_outliers": int(res.is_outlier.sum()),
           "hole_share": cut, "hole_share_nose": cut_nose, "drawn_pose_deg": rotation_deg(res.pose)}
    path = tmp / f"s{seed}_{sweep}_{level}.ply"
    write_scan(res, path)
    tip = res.pose[:3, :3] @ fp_true["9.3"] + res.pose[:3, 3]
    rec["profile_nose_tip"] = profile_check(load_scan(path, res.unit), tip * fit_unit(None, res), generic)
    t = time.perf_counter()
    try:
        cloud = load_scan(path, res.unit)
        fit = fit_neutral_to_scan(*generic, cloud, None, face_mask=reg["face"])
    except Exception as e:          # noqa: BLE001 - a refused or crashed fit is a result here
        rec.update(error=f"{type(e).__name__}: {e}", seconds=time.perf_counter() - t)
        return rec, None
    rec["seconds"] = time.perf_counter() - t
    m, Vf, d = measure(fit, res, cloud.points, (scene_t, Vt, scene_t.node("Face").triangles(), fp_true),
                       generic[1], reg)
    rec["metrics"] = m
    rec["diagnosis"] = diagnose(rec, reg)
    return rec, (Vf, fit.scene.node("Face").triangles(), d)


def diagnose(rec: dict, reg) -> str:
    """One line: where the error sits and what went wrong (pose, features, coverage)."""
    m = rec["metrics"]
    r = m["region_fit_to_truth_p95"]
    worst = sorted(r, key=r.get)[-2:][::-1]
    why = [f"worst regions {worst[0]} p95 {r[worst[0]]:.1f}, {worst[1]} {r[worst[1]]:.1f} mm"]
    missing = sorted({"nose_tip", "nose_bridge", "nose_base", "chin_boss", "mouth", "upper_lip", "lower_lip"}
                     - set(m["profile_features"]))
    if m["frame_rotation_deg"] > 3:
        why.append(f"pose wrong: fit frame turned {m['frame_rotation_deg']:.0f} deg from the truth")
    elif m["rigid_icp_correction_deg"] and m["rigid_icp_correction_deg"] > 3:
        why.append(f"profile pose off by {m['rigid_icp_correction_deg']:.1f} deg (ICP fixed it)")
    if m["face_coverage_share"] is not None and m["face_coverage_share"] < 0.8:
        why.append(f"coverage {m['face_coverage_share']:.0%}")
    nt = rec.get("profile_nose_tip", {})
    if nt.get("error_mm", 0) > 10:
        why.append(f"profile nose tip {nt['error_mm']:.0f} mm off")
    fp = m["worst_feature_points_mm"]
    k = max(fp, key=fp.get)
    why.append(f"worst FP {k} {fp[k]:.1f} mm")
    return "; ".join(why) + (f"; features not found: {', '.join(missing)}" if missing and len(missing) < 6 else "")


def plot(records, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = [("face_fit_to_truth_median", "face fit->truth median", "C0"),
              ("face_fit_to_truth_p95", "face fit->truth p95", "C1"),
              ("feature_point_median", "feature-point median", "C2")]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    for ax, (sweep, (field, levels, xlabel, _)) in zip(axes.ravel(), SWEEPS.items()):
        rows = [r for r in records if r["sweep"] == sweep]
        xs = sorted({r["level"] for r in rows})
        xv = [100 * x if sweep in ("holes", "outliers") else x for x in xs]
        for key, label, col in series:
            ys = [np.mean([r["metrics"][key] for r in rows if r["level"] == x and "metrics" in r] or [np.nan]) for x in xs]
            ax.plot(xv, ys, "o-", color=col, label=label + " (mean of the fits made)")
            for r in rows:
                if "metrics" in r:
                    ax.plot(100 * r["level"] if sweep in ("holes", "outliers") else r["level"], r["metrics"][key],
                            ".", color=col, alpha=0.4)
            ax.axhline(TARGETS[key], color=col, ls="--", lw=0.8)
        for r in rows:
            if "error" in r:
                ax.annotate("fit refused", (100 * r["level"] if sweep in ("holes", "outliers") else r["level"], 0.2),
                            color="red", fontsize=8)
        ax.set_xlabel(xlabel.replace("(share)", "(%)").replace("fraction", "fraction (%)"))
        ax.set_xlim(xv[0] - 0.05 * (xv[-1] - xv[0]), xv[-1] * 1.05)
        ax.set_ylabel("mm")
        ax.set_title(f"sweep: {sweep}")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Range-scan fit robustness (dashed: targets 0.3 / 1.0 / 1.5 mm)")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def failures_sheet(records, meshes, reg, out: Path, n: int = 3) -> list[dict]:
    """Front and side renders of the n worst fits (by face p95), heat = fit->truth distance on
    the face region (grey outside it), each labelled with the setting and the diagnosis."""
    import textwrap

    from headmodel import render

    ok = [i for i, r in enumerate(records) if "metrics" in r]
    worst = sorted(ok, key=lambda i: records[i]["metrics"]["face_fit_to_truth_p95"])[-n:][::-1]
    tiles, labels = [], []
    for i in worst:
        Vf, Ff, d = meshes[i]
        r, m = records[i], records[i]["metrics"]
        col = render.heat_colors(np.where(reg["face"], d, np.nan), 0.0, HEAT_MAX_MM)
        for view in ("front", "side"):
            cam = render.camera_preset(view, Vf.min(0), Vf.max(0), (440, 440))
            tiles.append(render.render_arrays(Vf, Ff, cam, colors=col, backend="numpy"))
        head = (f"seed {r['seed']}, {r['sweep']} = {r['level']:g}: face median {m['face_fit_to_truth_median']:.2f}, "
                f"p95 {m['face_fit_to_truth_p95']:.2f}, FP median {m['feature_point_median']:.2f} mm")
        labels += [head, "\n".join(textwrap.wrap("why: " + r["diagnosis"], 62))]
    sheet = render.contact_sheet(tiles, labels, cols=2, fontsize=8.5)
    sheet = render.add_title(sheet, "Worst range-scan fits (fit in the truth frame; heat: fit->truth, face region; "
                             "grey: outside it)", fontsize=10)
    render.save_png(out, render.add_colorbar(sheet, 0.0, HEAT_MAX_MM, label="fit->truth (mm)"))
    return [records[i] for i in worst]


def write_md(records, worst, out: Path, cmd: str, seconds: float) -> None:
    """The table; a hand-written '## Findings' section already in the file is kept."""
    old = out.read_text() if out.is_file() else ""
    keep = old[old.index("## Findings"):] if "## Findings" in old else "## Findings\n\n(to be written)\n"
    lines = ["# Range-scan fit: robustness study (issue 5)", "",
             f"Made by `{cmd}` ({seconds / 60:.1f} min; see the script's docstring for the protocol). "
             "One scanner setting swept from `ScannerSettings()` at a time; distances in mm in the truth's "
             "model frame (fit mapped through its `scan_to_model` and the true pose). Targets: face fit->truth "
             "median 0.3, p95 1.0, feature-point median 1.5 mm. Plot: `robustness_scan.png`; worst fits: "
             "`robustness_failures.png`; all numbers: `robustness_scan.json`.", "",
             "| sweep | level | seed | fit->truth median / p95 | truth->fit median / p95 | FP median | scan->fit median | "
             "drawn pose deg | profile nose tip off mm | holes on nose | worst region (p95) | s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        lv = f"{100 * r['level']:g} %" if r["sweep"] in ("holes", "outliers") else f"{r['level']:g}"
        nt = r.get("profile_nose_tip", {})
        tip = f"{nt['error_mm']:.1f}" if "error_mm" in nt else nt.get("error", "")
        extra = f"{r['drawn_pose_deg']:.1f} | {tip} | {100 * r['hole_share_nose']:.0f} %"
        if "error" in r:
            lines.append(f"| {r['sweep']} | {lv} | {r['seed']} | refused: {r['error']} | | | | {extra} | | |")
            continue
        m = r["metrics"]
        rp = m["region_fit_to_truth_p95"]
        w = max(rp, key=rp.get)
        lines.append(f"| {r['sweep']} | {lv} | {r['seed']} | {m['face_fit_to_truth_median']:.2f} / "
                     f"{m['face_fit_to_truth_p95']:.2f} | {m['face_truth_to_fit_median']:.2f} / "
                     f"{m['face_truth_to_fit_p95']:.2f} | {m['feature_point_median']:.2f} | "
                     f"{m['scan_to_fit_median']:.2f} | {extra} | {w} {rp[w]:.1f} | {r['seconds']:.1f} |")
    lines += ["", "Worst fits (`robustness_failures.png`):", ""]
    lines += [f"- seed {r['seed']} {r['sweep']}={r['level']:g}: {r['diagnosis']}" for r in worst]
    out.write_text("\n".join(lines) + "\n\n" + keep)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2], help="synthetic truth heads")
    ap.add_argument("--quick", action="store_true", help="smoke run: first and last level, first seed")
    ap.add_argument("--sweeps", nargs="+", default=list(SWEEPS), choices=list(SWEEPS))
    ap.add_argument("--hole-radius", type=float, default=12.0, help="hole sphere radius, mm")
    ap.add_argument("--out", type=Path, default=DOCS, help="folder for the json, png and md")
    args = ap.parse_args(argv)
    from headmodel.generic import generic_regions, load_generic_head
    from headmodel.makehuman.generic import load_generic

    g, generic = load_generic(), load_generic_head()
    reg = {"face": np.asarray(generic_regions()["face"], bool), **regions(generic[0].world_points("Face"))}
    seeds = args.seeds[:1] if args.quick else args.seeds
    t0 = time.perf_counter()
    records, meshes = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            truth = make_truth(seed, g)
            for sweep in args.sweeps:
                levels = SWEEPS[sweep][1]
                for level in ([levels[0], levels[-1]] if args.quick else levels):
                    rec, mesh = run_case(seed, sweep, level, truth, g, generic, reg, args, Path(tmp))
                    records.append(rec)
                    meshes.append(mesh)
                    m = rec.get("metrics")
                    print(f"seed {seed} {sweep:8s} {level:6g}: " + (rec["error"] if m is None else
                          f"fit->truth {m['face_fit_to_truth_median']:.2f}/{m['face_fit_to_truth_p95']:.2f} "
                          f"FP {m['feature_point_median']:.2f} scan->fit {m['scan_to_fit_median']:.2f} "
                          f"({rec['seconds']:.1f} s) {rec['diagnosis']}"), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    cmd = "python bench/robustness_scan.py" + (" --quick" if args.quick else "") + \
          ("" if args.seeds == [1, 2] else " --seeds " + " ".join(map(str, args.seeds)))
    seconds = time.perf_counter() - t0
    (args.out / "robustness_scan.json").write_text(json.dumps(
        {"command": cmd, "seconds": seconds, "hole_radius_mm": args.hole_radius, "targets_mm": TARGETS,
         "sweeps": {k: {"field": v[0], "levels": v[1], "fixed": v[3]} for k, v in SWEEPS.items()},
         "records": records}, indent=1) + "\n")
    plot(records, args.out / "robustness_scan.png")
    worst = failures_sheet(records, meshes, reg, args.out / "robustness_failures.png") if any(meshes) else []
    write_md(records, worst, args.out / "robustness_scan.md", cmd, seconds)
    print(f"done in {seconds:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
