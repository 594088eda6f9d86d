"""Accuracy of the ADT synthesizer on a synthetic subject (issue 6's measurements).

    .venv/bin/python bench/measure_adt_accuracy.py SUBJECT [--scans N] [--captures NAMES]
        [--no-exports] [--fit-cache FIT.pkl] [-o report.json]

1. Fit the subject's neutral scan (the pipeline's own fit).
2. Same-topology exports *of the fitted neutral*: the truth motion of every capture applied
   to the fitted vertices (rotated into the fitted frame).  The synthesizer's tables are
   played back at each captured amplitude and compared with the export (target: mean error
   <= 0.01 mm); between captures they are compared with the dense truth, next to the best
   piecewise-linear answer with the same interval borders (target ratio <= 1.2).
3. Scan captures: registered to the fitted neutral; each fitted vertex's displacement is
   compared with the truth displacement at the same point of the face surface (closest
   point on the truth neutral near the vertex's own counterpart, displacement interpolated
   there; target mean <= 0.3 mm), next to the floor of the registration's motion prior
   (bench/registration_floor.py: the prior fitted to the true motion itself).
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


def interpolation_limits(z, caps) -> dict:
    """Per curved motion (truth frame, Face): why exact captures and ratio <= 1.2 conflict.

    - ``best_pl_capture_miss_mm``: how far the best piecewise-linear answer with the
      synthesizer's borders misses the captures themselves (worst capture, mean over
      vertices); with one capture per interval the table reproducing them is unique;
    - with every other dense truth amplitude captured instead (more captures than
      intervals, fitted by least squares as the issue allows): the ratio to the best PL
      with those borders, and the worst capture's error.
    """
    from adt_synthesis.intervals import choose_borders, evaluate_piecewise, fit_displacements

    by_key: dict[str, list] = {}
    for c in caps:
        by_key.setdefault(c["key"], []).append(c)
    out = {}
    for key, cs in by_key.items():
        k = key.replace(":", "_")
        if f"{k}/Face/displacement" not in z:
            continue
        amps, D = z[f"{k}/amplitudes"], z[f"{k}/Face/displacement"]   # (n,), (n, V_moving, 3)
        A, DD = amps[amps != 0], D[amps != 0]
        capF = np.array([c["value"] for c in cs])
        capD = D[[c["amplitude_index"] for c in cs]]
        b = choose_borders(capF, bidirectional=True)
        err = lambda F, B, Dk, M: np.linalg.norm(evaluate_piecewise(F, B, Dk, 1.0) - M, axis=2).mean(axis=1)  # noqa: E731
        best = fit_displacements(A, DD, b, 1.0)
        if err(A, b, best, DD).mean() < 1e-6:
            continue                        # linear: any answer through the captures is exact
        pos = A[A > 0]
        sel = np.r_[pos[1::2], capF[capF < 0]]
        idx = [list(amps).index(a) for a in sel]
        b2 = choose_borders(sel, bidirectional=True)
        D2 = fit_displacements(sel, D[idx], b2, 1.0)
        out[key] = {"best_pl_capture_miss_mm": float(err(capF, b, best, capD).max()),
                    "denser_captures": len(sel), "denser_borders": b2.tolist(),
                    "denser_ratio": float(err(A, b2, D2, DD).mean() / err(A, b2, fit_displacements(A, DD, b2, 1.0), DD).mean()),
                    "denser_capture_error_mm": float(err(sel, b2, D2, D[idx]).max())}
    return out


def _fap(c) -> int:
    from headmodel.faps import fap_number

    return {"expression": 2, "viseme": 1}.get(c["kind"]) or fap_number(c["name"])


def _values(fap, name, amplitude):
    from headmodel.adt_eval import fap_values

    # viseme and expression tables take their name as shorthand: {"aa": 42}, {"joy": 63}
    return fap_values({name if fap in (1, 2) else fap: amplitude})


def scan_accuracy(subject, fit, truth_scene, z, caps, n_scans: int, only=None) -> dict:
    """Mean |registered - true| displacement at the same surface point, per scan capture."""
    from adt_synthesis.registration import register_scan
    from fitting.rigid import invert, transform_points
    from fitting.scan.cleaning import UNITS_MM, load_scan
    from headmodel.generic import generic_regions
    from headmodel.geometry import vertex_normals
    from registration_floor import prior_floor

    regions = generic_regions()
    M, R = _alignment(truth_scene, fit.scene)
    Vt = truth_scene.world_points("Face")
    Ft = truth_scene.node("Face").triangles()
    Vf = fit.scene.world_points("Face")
    tri, bary = _same_points(transform_points(invert(M), Vf), Vt, Ft)
    unit = UNITS_MM[subject.units]
    guess = np.asarray(fit.scan_to_model) @ np.diag([1 / unit] * 3 + [1.0])
    face = regions["face"]
    normals = vertex_normals(Vf, fit.scene.node("Face").triangles())
    Mrot = fit.scene.world_matrix("Face")[:3, :3]
    colour_gradient = _truth_colour_gradient(truth_scene, Vf, fit.scene.node("Face").triangles(), tri, bary)
    out = {}
    picked = [c for c in caps if c.get("scan")][::max(1, len(caps) // max(n_scans, 1))][:n_scans]
    if only:                                # by capture key ("open_jaw") or scan file stem
        picked = [c for c in caps if c.get("scan") and (c["key"] in only or Path(c["scan"]).stem in only)]

    from subject.manifest import Capture as ManifestCapture

    # HEADFORGE_REST=0: without the last stage that rests the registration on the capture
    rest = os.environ.get("HEADFORGE_REST", "1") != "0"

    # the pipeline's texture-flow step with a coloured neutral scan (HEADFORGE_TEXTURE_FLOW=0: without)
    neutral = load_scan(subject.neutral_scan, subject.units)
    texture = neutral if neutral.colors is not None and os.environ.get("HEADFORGE_TEXTURE_FLOW", "1") != "0" else None

    def reg(path, prior=None, mode="auto"):
        scan = neutral if Path(path) == Path(subject.neutral_scan) else load_scan(path, subject.units)
        return register_scan(fit.scene, scan, rigid_mask=regions["rigid"],
                             scan_to_model_guess=guess, feature_points=fit.feature_points,
                             prior=prior, mode=mode, vertex_colors=fit.vertex_colors, rest_on_capture=rest,
                             neutral_texture=texture)

    base = {}                               # as the pipeline does (adt_synthesis.personalize)
    for c in picked:
        t = time.perf_counter()
        mc = ManifestCapture(subject.root / c["scan"], c["kind"], _fap(c), c["name"], c["value"])
        prior = _chosen_prior(mc, fit)
        r = reg(subject.root / c["scan"], prior, os.environ.get("HEADFORGE_REGISTRATION", "auto"))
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
                                     "seconds": time.perf_counter() - t,
                                     "registration": mode, "prior_fit": r.metrics.get("prior_fit"),
                                     "color_slide": r.metrics.get("color_slide"),
                                     "scan_to_fit_mm": r.metrics.get("scan_to_fit_mm"),
                                     "rest_on_capture": r.metrics.get("rest_on_capture"),
                                     "texture_flow": r.metrics.get("texture_flow"),
                                     "coverage": r.metrics.get("coverage"),
                                     "prior_floor": prior_floor(prior, true, face, normals, Mrot, colour_gradient)}
    return out


def _truth_colour_gradient(truth_scene, Vf, F, tri, bary) -> np.ndarray:
    """(V, 3, 3) gradient along the fitted Face of the truth's skin colour at each fitted
    vertex's surface point (the colour the synthetic scanner images, per vertex of the truth
    and linear over its triangles; channels in [0, 1] per mm)."""
    from headmodel.generic import generic_dir
    from headmodel.geometry import vertex_gradient
    from synth.stages import _vertex_colors

    Ft = truth_scene.node("Face").triangles()
    # _vertex_colors runs over the shapes in file order: the Face's rows start after the
    # shapes before it.  The synthetic truth's textures are the generic head's.
    start = 0
    for shape, _ in truth_scene.shapes():
        if shape.geometry.name == "Face":
            break
        start += shape.geometry.n_points
    C = _vertex_colors(truth_scene, generic_dir())[start:start + truth_scene.node("Face").n_points]
    return vertex_gradient(Vf, F, np.einsum("nk,nkc->nc", bary, C[Ft[tri]]))


def _same_points(Q, Vt, Ft):
    """(tri (V,), bary (V, 3)): each fitted vertex's point on the truth surface (Q (V, 3) in
    the truth's frame, same vertex order as Vt).  The closest point, on the skin near the
    vertex's own counterpart along the mesh (within 10 mm, or twice the vertex's offset from
    it), so a vertex of the closed upper lip is not given the lower lip's motion;
    HEADFORGE_CORRESPONDENCE=closest takes the plain closest point (the earlier measure)."""
    from headmodel.surface_correspondence import point_to_surface_near
    from headmodel.surface_distance import point_to_surface

    if os.environ.get("HEADFORGE_CORRESPONDENCE") == "closest":
        return point_to_surface(Q, Vt, Ft)[2:]
    offset = np.linalg.norm(Q - Vt, axis=1)
    return point_to_surface_near(Q, Vt, Ft, np.arange(len(Q)), np.maximum(10.0, 2.0 * offset))[2:]


def _chosen_prior(capture, fit):
    """The prior the pipeline uses, or (env HEADFORGE_PRIOR) 'fixed': the generic table at
    the captured amplitude as it is (the earlier registration); 'own': only the captured
    parameter's amplitude fitted; 'family' (default): with the related generic tables."""
    from adt_synthesis.personalize import _prior

    how = os.environ.get("HEADFORGE_PRIOR", "family")
    prior = _prior(capture, fit, related=how == "family")
    return prior.points() if how == "fixed" and prior is not None else prior


def _fit(subject, cache: Path | None):
    """The pipeline's neutral fit, or its pickle (the fit is the slow, unchanging part while
    registration is being worked on)."""
    import pickle

    from pipeline.build_fit import fit_neutral

    if cache is not None and cache.is_file():
        return pickle.loads(cache.read_bytes())
    fit = fit_neutral(subject, log=lambda *_: None)
    if cache is not None:
        cache.write_bytes(pickle.dumps(fit))
    return fit


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("subject", type=Path)
    ap.add_argument("--scans", type=int, default=4, help="scan captures to register")
    ap.add_argument("--captures", help="comma-separated capture keys or scan file stems to register "
                    "instead of the --scans sample (open_jaw,lift_r_cheek_150_scan)")
    ap.add_argument("--no-exports", action="store_true", help="skip the same-topology export part")
    ap.add_argument("--fit-cache", type=Path, help="pickle of the neutral fit: read if present, else written")
    ap.add_argument("-o", "--output", type=Path)
    a = ap.parse_args(argv)
    from subject.manifest import read_manifest

    subject = read_manifest(a.subject / "subject.toml")
    fit = _fit(subject, a.fit_cache)
    truth_scene, z, caps = _truth(a.subject)
    rep = {"exports": {} if a.no_exports else export_accuracy(fit, truth_scene, z, caps)}
    if not a.no_exports:
        rep["interpolation_limits"] = interpolation_limits(z, caps)
    only = set(a.captures.split(",")) if a.captures else None
    if a.scans or only:
        rep["scans"] = scan_accuracy(subject, fit, truth_scene, z, caps, a.scans, only)
    for key, r in rep["exports"].items():
        if "ratio" not in r:
            print(f"{key:24s} rigid: {', '.join(r['transforms'])}")
            continue
        linear = r["best_piecewise_mean_error_mm"] < 1e-6     # both ~0: a ratio says nothing
        print(f"{key:24s} at captures {max(r['capture_mean_error_mm']):.2e} mm   between {r['between_mean_error_mm']:.4f}"
              f" vs best PL {r['best_piecewise_mean_error_mm']:.4f} mm  "
              + ("linear" if linear else f"ratio {r['ratio']:.2f}"))
    for key, r in rep.get("interpolation_limits", {}).items():
        print(f"{key:24s} best PL misses captures by {r['best_pl_capture_miss_mm']:.4f} mm; with "
              f"{r['denser_captures']} captures (LSQ) ratio {r['denser_ratio']:.2f}, captures off by "
              f"{r['denser_capture_error_mm']:.4f} mm")
    for f, r in rep.get("scans", {}).items():
        floor = r["prior_floor"]
        print(f"{f:32s} mean {r['mean_error_mm']:.3f} mm (moving {r['moving_mean_error_mm']}) "
              f"true max {r['true_motion_max_mm']:.2f} mm, scan-to-fit median "
              f"{r['scan_to_fit_mm']['median']:.3f} mm, {r['seconds']:.1f} s"
              + (f"; prior's floor {floor['floor_mm']:.3f}, along the surface {floor['floor_along_surface_mm']:.3f}"
                 f" (unseen by 8-bit colour {floor['floor_unseen_by_colour_mm']:.3f})" if floor else ""))
    if a.output:
        a.output.write_text(json.dumps(rep, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
