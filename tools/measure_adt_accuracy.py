"""Accuracy of the ADT synthesizer on a synthetic subject (issue 6's measurements).

    .venv/bin/python tools/measure_adt_accuracy.py SUBJECT [--scans N] [-o report.json]

1. Fit the subject's neutral scan (the pipeline's own fit).
2. Same-topology exports *of the fitted neutral*: the truth motion of every capture applied
   to the fitted vertices (rotated into the fitted frame).  The synthesizer's tables are
   played back at each captured amplitude and compared with the export (target: mean error
   <= 0.01 mm); between captures they are compared with the dense truth, next to the best
   piecewise-linear answer with the same interval borders (target ratio <= 1.2).
3. Scan captures: registered to the fitted neutral; each fitted vertex's displacement is
   compared with the truth displacement at the same point of the face surface (closest
   point on the truth neutral, displacement interpolated there; target mean <= 0.3 mm).
"""

from __future__ import annotations

import argparse
import os
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from adt_synthesis.intervals import best_piecewise_error  # noqa: E402
from adt_synthesis.synthesizer import Capture, synthesize_adt  # noqa: E402


def _truth(subject: Path):
    from headmodel.formats import vrml97

    z = np.load(subject / "truth" / "expressions.npz")
    caps = json.loads((subject / "truth" / "captures.json").read_text())["captures"]
    return vrml97.read(subject / "truth" / "neutral.wrl"), z, caps


def _motion(z, key: str, mesh: str, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """(amplitudes (n,), displacement (n, V, 3)) of one motion key on one mesh."""
    k = key.replace(":", "_")
    amps = z[f"{k}/amplitudes"]
    D = np.zeros((len(amps), n_vertices, 3))
    if f"{k}/{mesh}/vertices" in z:
        D[:, z[f"{k}/{mesh}/vertices"]] = z[f"{k}/{mesh}/displacement"]
    return amps, D


def _alignment(truth_scene, fitted):
    from fitting.rigid import umeyama
    from headmodel.generic import generic_regions

    m = generic_regions()["face"]
    M = umeyama(truth_scene.world_points("Face")[m], fitted.world_points("Face")[m])
    s = np.cbrt(np.linalg.det(M[:3, :3]))
    return M, M[:3, :3] / s


def export_accuracy(fit, truth_scene, z, caps) -> dict:
    """Per parameter: error at captures (mm) and between captures vs the best PL answer."""
    from headmodel.adt import fapu_scale
    from headmodel.adt_eval import compile_adt

    _, R = _alignment(truth_scene, fit.scene)
    meshes = fit.scene.meshes()
    by_key: dict[str, list] = {}
    for c in caps:
        by_key.setdefault(c["key"], []).append(c)
    captures = []
    for key, cs in by_key.items():
        for c in cs:
            pts = {}
            for name, ifs in meshes.items():
                amps, D = _motion(z, key, name, ifs.n_points)
                pts[name] = ifs.points + D[c["amplitude_index"]] @ R.T
            captures.append(Capture(_fap(c), c["name"], c["value"], pts))
    adt = synthesize_adt(fit.scene, captures, fit.fapu)
    compiled = compile_adt(adt, fit.scene)
    out = {}
    for key, cs in by_key.items():
        c0 = cs[0]
        fap, name = _fap(c0), c0["name"]
        amps, D = _motion(z, key, "Face", meshes["Face"].n_points)
        D = D @ R.T
        moving = np.abs(D).max(axis=(0, 2)) > 1e-6
        errs = []
        for c in cs if moving.any() else []:
            got = compiled.deform(_values(fap, name, c["value"]))["Face"] - meshes["Face"].points
            errs.append(float(np.linalg.norm(got - D[c["amplitude_index"]], axis=1)[moving].mean()))
        table = adt.table(fap, name if fap in (1, 2) else None)
        mt = next((m for m in table.meshes if m.node == "Face"), None) if table else None
        if mt is None or not moving.any():
            # a rigid part (eyeball) written as a Transform table: no Face vertices to score
            out[key] = {"transforms": [f"{t.node} {t.field}" for t in (table.transforms if table else [])],
                        "capture_mean_error_mm": errs if moving.any() else []}
            continue
        dense = np.array([a for a in amps if a != 0])
        dense_D = np.stack([D[list(amps).index(a)] for a in dense])[:, moving]
        scale = fapu_scale(fit.fapu, fap)
        adt_err = np.array([np.linalg.norm(
            compiled.deform(_values(fap, name, a))["Face"][moving] - meshes["Face"].points[moving]
            - dense_D[i], axis=1).mean() for i, a in enumerate(dense)])
        best = best_piecewise_error(dense, dense_D, mt.borders, scale)
        out[key] = {"borders": mt.borders.tolist(), "capture_mean_error_mm": errs,
                    "between_mean_error_mm": float(adt_err.mean()),
                    "best_piecewise_mean_error_mm": float(best.mean()),
                    "ratio": float(adt_err.mean() / max(best.mean(), 1e-12))}
    return out


def _fap(c) -> int:
    from headmodel.faps import fap_number

    return {"expression": 2, "viseme": 1}.get(c["kind"]) or fap_number(c["name"])


def _values(fap, name, amplitude):
    from headmodel.adt_eval import fap_values

    # viseme and expression tables take their name as shorthand: {"aa": 42}, {"joy": 63}
    return fap_values({name if fap in (1, 2) else fap: amplitude})


def scan_accuracy(subject, fit, truth_scene, z, caps, n_scans: int) -> dict:
    """Mean |registered - true| displacement at the same surface point, per scan capture."""
    from adt_synthesis.registration import register_scan
    from fitting.rigid import invert, transform_points
    from fitting.scan_cleaning import UNITS_MM, load_scan
    from headmodel.generic import generic_regions
    from headmodel.surface_distance import point_to_surface

    regions = generic_regions()
    M, R = _alignment(truth_scene, fit.scene)
    Vt = truth_scene.world_points("Face")
    Ft = truth_scene.node("Face").triangles()
    Vf = fit.scene.world_points("Face")
    _, _, tri, bary = point_to_surface(transform_points(invert(M), Vf), Vt, Ft)
    unit = UNITS_MM[subject.units]
    guess = np.asarray(fit.scan_to_model) @ np.diag([1 / unit] * 3 + [1.0])
    face = regions["face"]
    out = {}
    picked = [c for c in caps if c.get("scan")][::max(1, len(caps) // max(n_scans, 1))][:n_scans]

    from adt_synthesis.personalize import _prior
    from pipeline.manifest import Capture as ManifestCapture

    def reg(path, prior=None, mode="auto"):
        return register_scan(fit.scene, load_scan(path, subject.units), rigid_mask=regions["rigid"],
                             scan_to_model_guess=guess, feature_points=fit.feature_points,
                             prior=prior, mode=mode, vertex_colors=fit.vertex_colors)

    base = {}                               # as the pipeline does (adt_synthesis.personalize)
    for c in picked:
        t = time.perf_counter()
        mc = ManifestCapture(subject.root / c["scan"], c["kind"], _fap(c), c["name"], c["value"])
        r = reg(subject.root / c["scan"], _prior(mc, fit), os.environ.get("HEADFORGE_REGISTRATION", "auto"))
        mode = r.metrics["registration"]
        if mode not in base:
            base[mode] = reg(subject.neutral_scan, mode=mode).points["Face"]
        got = r.points["Face"] - base[mode]
        _, D = _motion(z, c["key"], "Face", len(Vt))
        d = D[c["amplitude_index"]]
        true = np.einsum("nk,nkc->nc", bary, d[Ft[tri]]) @ R.T
        moving = face & (np.linalg.norm(true, axis=1) > 0.05)
        err = np.linalg.norm(got - true, axis=1)
        out[Path(c["scan"]).name] = {"mean_error_mm": float(err[face].mean()),
                                     "moving_mean_error_mm": float(err[moving].mean()) if moving.any() else None,
                                     "true_motion_max_mm": float(np.linalg.norm(true, axis=1).max()),
                                     "seconds": time.perf_counter() - t}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("subject", type=Path)
    ap.add_argument("--scans", type=int, default=4, help="scan captures to register")
    ap.add_argument("-o", "--output", type=Path)
    a = ap.parse_args(argv)
    from pipeline.build_fit import fit_neutral
    from pipeline.manifest import read_manifest

    subject = read_manifest(a.subject / "subject.toml")
    fit = fit_neutral(subject, log=lambda *_: None)
    truth_scene, z, caps = _truth(a.subject)
    rep = {"exports": export_accuracy(fit, truth_scene, z, caps)}
    if a.scans:
        rep["scans"] = scan_accuracy(subject, fit, truth_scene, z, caps, a.scans)
    for key, r in rep["exports"].items():
        if "ratio" not in r:
            print(f"{key:24s} rigid: {', '.join(r['transforms'])}")
            continue
        print(f"{key:24s} at captures {max(r['capture_mean_error_mm']):.2e} mm   between {r['between_mean_error_mm']:.4f}"
              f" vs best PL {r['best_piecewise_mean_error_mm']:.4f} mm  ratio {r['ratio']:.2f}")
    for f, r in rep.get("scans", {}).items():
        print(f"{f:32s} mean {r['mean_error_mm']:.3f} mm (moving {r['moving_mean_error_mm']}) "
              f"true max {r['true_motion_max_mm']:.2f} mm, {r['seconds']:.1f} s")
    if a.output:
        a.output.write_text(json.dumps(rep, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
