"""Fitted model versus ground truth: the numbers behind ``headforge evaluate``.

The truth folder's layout is ``synth/TRUTH.md``.  Every key names its unit (``_mm``,
``_deg``, ``_share`` in [0, 1]); distance summaries are
:func:`headmodel.surface_distance.distance_stats` plus the sample count ``n``.

- ``face_vertex_error_mm``: |fitted Face vertex i - true Face vertex i| over the face region,
  when the two Faces share the generic topology (``all_face_vertex_error_mm``: every vertex);
- ``face_fit_to_truth_mm`` / ``face_truth_to_fit_mm``: one-sided point-to-surface distances
  from one head's face-region vertices to the other's whole Face, so the region's border does
  not inflate them (fitting-anchors §4);
- ``face_normal_deviation_deg``: fitted vertex normals against the true surface normal at the
  closest points;
- ``feature_point_error_mm``: per MPEG-4 feature point;
- ``scan_to_model_error_mm``: true face-region points sent to the scan by the true pose and
  back by the fit's ``scan_to_model``, compared in the truth's frame.  The fit's model frame
  is a convention (docs/README.md: the person sits where the generic head, scaled about its
  eyes' midpoint, would), the truth's is the generator's, so this includes the constant
  offset between the two frames: 24 mm for a subject whose MakeHuman shape moves the face
  that far from the generic's place, while the registration is right to 0.4 mm.
  ``scan_placement_error_mm`` (shared topology) takes that offset out by first matching the
  frames with the rigid motion that best lays the fitted face region on the true one; the
  offset itself is ``model_frame_offset_mm``;
- ``scan_to_fit_mm``, ``scan_to_truth_mm``: scan points to the fitted / true whole head
  (``scan_inliers_to_fit_mm`` without the known outliers);
- ``warnings``: reasons to think the truth is not this model's subject (the names differ,
  or the face lies farther from the truth than any fit does).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from synth.truth import FACE, Truth, as_mask, as_matrix, head_arrays, read_json, read_truth
import tomllib
from headmodel import render, surface_distance as sd
from headmodel.atomic import atomic_write_text
from headmodel.feature_points import feature_point_positions, read_feature_points
from headmodel.formats import read_mesh, vrml97
from headmodel.geometry import apply_matrix, matrix_axis_angle, vertex_normals
from headmodel.scenegraph import Transform
from headmodel.surface_distance import distance_stats
from pipeline.model_dir import metrics_name, model_wrl

__all__ = ["evaluate", "write_report", "face_region"]


def evaluate(model, truth_dir, *, scan=None, heatmap=None, backend: str = "auto",
             alignment: str = "auto") -> dict:
    """Compare a fitted model (a model directory or its .wrl) with a truth folder.

    scan      : scan file for the scan metrics (default: the one scan_pose.json names, if any)
    heatmap   : PNG path for the per-vertex error picture on the fitted Face, or None
    backend   : renderer for the heat map ('auto' | 'numpy' | 'open3d')
    alignment : where a face sits on its skull is something no scan shows, so every fit
                picks its model frame by a convention; the surface errors should not count
                the difference of conventions.  'scan' compares both heads in the scan's
                frame (the fit through its ``scan_to_model``, the truth through its true
                pose: no fitting involved); 'rigid' first moves the fitted head by the rigid
                motion that best takes its face-region vertices onto the truth's (shared
                topology; the NoW protocol aligns this way); 'none' compares the
                coordinates as written; 'auto' (default) is 'scan' when both poses are
                known, else 'rigid'.  The scan placement numbers do not use it (module docstring).
    returns the report dict (NaN becomes null in :func:`write_report`)
    """

    wrl = model_wrl(model)
    fitted = vrml97.read(wrl)
    truth = read_truth(truth_dir)
    Vf, Ff = _face(fitted, wrl)
    Vt, Ft = _face(truth.scene, truth.root / "neutral.wrl")
    shared = Vf.shape == Vt.shape and Ff.shape == Ft.shape and bool((Ff == Ft).all())
    mask_f, region = face_region(len(Vf), truth.face_mask if shared else None)
    mask_t = mask_f if shared else face_region(len(Vt), truth.face_mask)[0]
    report: dict = {"model": str(wrl), "truth": str(truth.root), "topology_shared": shared,
                    "face_region": region, "face_region_vertices": int(mask_f.sum())}
    raw_fitted, raw_face = fitted, Vf[mask_f] if shared else None
    if alignment not in ("auto", "scan", "rigid", "none"):
        raise InputError(f"alignment must be auto, scan, rigid or none, got {alignment!r}")
    s2m = _fit_scan_to_model(wrl)
    if alignment == "auto":
        alignment = "scan" if s2m is not None and truth.scan_pose is not None else "rigid"
    if alignment == "scan" and (s2m is None or truth.scan_pose is None):
        raise InputError("alignment 'scan' needs the fit's metrics.json scan_to_model and the truth's scan pose",
                         path=wrl.parent)
    M = None
    if alignment == "scan":
        M = np.linalg.inv(truth.scan_pose) @ np.linalg.inv(s2m)
    elif alignment == "rigid" and shared:
        from fitting.rigid import umeyama

        M = umeyama(Vf[mask_f], Vt[mask_f], with_scale=False)
    if M is not None:
        fitted, report["alignment"] = _align(fitted, M, alignment)
        Vf, Ff = _face(fitted, wrl)
    else:
        report["alignment"] = {"kind": "none"}
    err = None
    if shared:
        err = np.linalg.norm(Vf - Vt, axis=1)
        report["face_vertex_error_mm"] = _stats(err[mask_f])
        report["face_vertex_under_1mm_share"] = float(np.mean(err[mask_f] < 1.0)) if mask_f.any() else None
        report["all_face_vertex_error_mm"] = _stats(err)
    d_all, _, tri, bary = sd.point_to_surface(Vf, Vt, Ft)
    report["face_fit_to_truth_mm"] = _stats(d_all[mask_f])
    report["face_truth_to_fit_mm"] = _stats(sd.point_to_surface(Vt[mask_t], Vf, Ff)[0])
    dev = sd.normal_deviation_deg(Vf[mask_f], vertex_normals(Vf, Ff)[mask_f], Vt, Ft,
                                  tri=tri[mask_f], bary=bary[mask_f])
    report["face_normal_deviation_deg"] = _stats(dev)
    report.update(_feature_point_errors(fitted, wrl, truth, shared))
    report.update(_scan_metrics(raw_fitted, wrl, truth, scan, Vt[mask_t], raw_face))
    warnings = _mismatch_warnings(wrl, truth, report)
    if warnings:
        report["warnings"] = warnings
    if heatmap is not None:
        _heatmap(Vf, Ff, err if shared else d_all, mask_f, heatmap, backend)
        report["heatmap"] = str(heatmap)
    return report


def _fit_scan_to_model(wrl: Path):
    metrics = wrl.parent / "metrics.json"
    if not metrics.is_file():
        return None
    value = read_json(metrics).get("scan_to_model")
    return None if value is None else as_matrix(value, metrics, "scan_to_model")


def _align(fitted, M, kind: str):
    """The fitted scene moved by the (4, 4) motion M (rotation + translation; a scan pose's
    unit scale cancels between the two poses), with a report entry."""

    U, _, Vt = np.linalg.svd(M[:3, :3])
    R = U @ Vt
    scale = float(np.cbrt(abs(np.linalg.det(M[:3, :3]))))
    out = fitted.copy()
    rot = matrix_axis_angle(R)
    out.roots = [Transform("EvaluationAlignment", list(out.roots), translation=M[:3, 3], rotation=rot,
                           scale=np.full(3, scale))]
    info = {"kind": kind, "rotation_deg": float(np.degrees(rot[3])),
            "translation_mm": float(np.linalg.norm(M[:3, 3])), "scale": scale, "matrix": M.tolist()}
    return out, info


def write_report(report: dict, path) -> None:
    """Write the report as JSON (atomically), NaN as null."""

    atomic_write_text(path, json.dumps(_json_ready(report), indent=1) + "\n")


def face_region(n: int, truth_mask=None) -> tuple[np.ndarray, str]:
    """(n,) bool face region over a Face of n vertices, and where it came from: the truth's
    face_mask.npy, else the generic head's 'face' region, else every vertex."""
    if truth_mask is not None and len(truth_mask) == n:
        return truth_mask, "truth face_mask.npy"
    try:
        from headmodel.generic import generic_regions

        return as_mask(generic_regions()["face"], n, "generic face region"), "generic face region"
    except (ImportError, KeyError, OSError, ValueError):   # InputError is a ValueError
        return np.ones(n, bool), "all Face vertices"


# -- the parts of the report ---------------------------------------------------------------
def _feature_point_errors(fitted, wrl: Path, truth: Truth, shared: bool) -> dict:
    """Per-point errors; the fit's points come from its own feature_points.json, else (same
    topology) from the truth's definitions evaluated on the fitted head."""

    own = wrl.parent / "feature_points.json"
    try:
        true_pos = truth.positions or feature_point_positions(truth.scene, truth.points)
        defs = read_feature_points(own) if own.is_file() else (truth.points if shared else {})
        fit_pos = feature_point_positions(fitted, defs)
    except (ValueError, KeyError, IndexError, TypeError) as e:
        raise InputError(f"feature points do not fit the model ({e})", path=own) from None
    per = {k: float(np.linalg.norm(fit_pos[k] - true_pos[k])) for k in true_pos if k in fit_pos}
    if not per:
        return {}
    return {"feature_point_error_mm": per, "feature_point_error_stats_mm": _stats(list(per.values()))}


def _scan_metrics(fitted, wrl: Path, truth: Truth, scan, true_face, fit_face=None) -> dict:
    """fit_face: the fitted face region as written, vertex for vertex with true_face (shared
    topology), or None."""

    out: dict = {}
    s2m = _fit_scan_to_model(wrl)
    if s2m is not None and truth.scan_pose is not None:
        back = apply_matrix(apply_matrix(true_face, truth.scan_pose), s2m)
        out["scan_to_model_error_mm"] = _stats(np.linalg.norm(back - true_face, axis=1))
        if fit_face is not None and len(fit_face) >= 3:
            from fitting.rigid import umeyama

            # fit frame -> truth frame as the face shapes say, independent of the scan
            A = umeyama(fit_face, true_face, with_scale=False)
            out["scan_placement_error_mm"] = _stats(np.linalg.norm(apply_matrix(back, A) - true_face, axis=1))
            out["model_frame_offset_mm"] = _stats(np.linalg.norm(apply_matrix(fit_face, A) - fit_face, axis=1))
    path = Path(scan) if scan is not None else truth.scan_path
    if path is None or (scan is None and not path.is_file()):
        return out

    P = read_mesh(path).points
    out["scan"] = str(path)
    inliers = None
    if scan is None and truth.scan_outlier is not None and len(truth.scan_outlier) == len(P):
        inliers = ~truth.scan_outlier
    if truth.scan_pose is not None:
        Vh, Fh, _ = head_arrays(truth.scene)
        d = sd.point_to_surface(apply_matrix(P, np.linalg.inv(truth.scan_pose)), Vh, Fh)[0]
        out["scan_to_truth_mm"] = _stats(d)
    if s2m is not None:
        Vh, Fh, _ = head_arrays(fitted)
        d = sd.point_to_surface(apply_matrix(P, s2m), Vh, Fh)[0]
        out["scan_to_fit_mm"] = _stats(d)
        if inliers is not None:
            out["scan_inliers_to_fit_mm"] = _stats(d[inliers])
    return out


# every fit of the robustness study (docs/robustness_scan.md) lay within about 1 mm of its
# truth; another person's face lies centimetres away
MISMATCH_FIT_TO_TRUTH_MM = 5.0


def _mismatch_warnings(wrl: Path, truth: Truth, report: dict) -> list[str]:
    """One message when the truth looks like another subject's (empty list otherwise)."""

    reasons = []
    fitted_from, truth_of = metrics_name(wrl.parent), _truth_subject(truth.root)
    if fitted_from and truth_of and fitted_from != truth_of:
        reasons.append(f"the model was fitted from subject {fitted_from!r} (metrics.json), "
                       f"the truth is of {truth_of!r} (subject.toml)")
    med = (report.get("face_fit_to_truth_mm") or {}).get("median")
    if med is not None and med > MISMATCH_FIT_TO_TRUTH_MM:
        reasons.append(f"fit -> truth median {med:.1f} mm, beyond any plausible fit "
                       f"(> {MISMATCH_FIT_TO_TRUTH_MM:g} mm)")
    if not reasons:
        return []
    return [f"the truth {truth.root} may belong to another subject: " + "; ".join(reasons)]


def _truth_subject(root: Path) -> str | None:
    """The name in subject.toml beside the truth folder (TRUTH.md: SUBJECT/truth), or None."""

    try:
        name = tomllib.loads((root.parent / "subject.toml").read_text()).get("name")
    except (OSError, ValueError):          # TOMLDecodeError is a ValueError
        return None
    return name if isinstance(name, str) and name else None


def _heatmap(V, F, err, mask, path, backend: str) -> None:
    """Front and three-quarter views of the fitted Face coloured by err (V,) mm, 0 .. p95."""

    vmax = max(float(np.percentile(err[mask] if mask.any() else err, 95)), 1e-6)
    colors = render.heat_colors(err, 0.0, vmax)
    try:
        tiles = [render.render_arrays(V, F, render.camera_preset(view, V.min(0), V.max(0), (384, 384)),
                                      colors=colors, backend=backend) for view in ("front", "three_quarter")]
    except (ValueError, RuntimeError) as e:
        raise InputError(f"cannot draw the heat map: {e}") from None
    sheet = render.contact_sheet(tiles, ["front", "three-quarter"], cols=2)
    render.save_png(path, render.add_colorbar(sheet, 0.0, vmax, label="Face error (mm)"))


def _face(scene, path) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) world points and (T, 3) triangles of the Face."""
    try:
        ifs = scene.node(FACE)
    except KeyError:
        raise InputError(f"the model has no IndexedFaceSet DEF {FACE}", path=path) from None
    return scene.world_points(FACE), ifs.triangles()


def _stats(d) -> dict:
    d = np.asarray(d, dtype=np.float64).reshape(-1)
    return {**distance_stats(d), "n": int(len(d))}


def _json_ready(x):
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
