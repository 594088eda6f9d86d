"""A personalized model's ADT: its own tables from its captures, the generic head's elsewhere.

Per capture: a same-topology export is compared directly, a scan registered rigidly on
the still regions and then non-rigidly from the generic motion of its parameter fitted to
the scan (:mod:`adt_synthesis.registration`, :mod:`adt_synthesis.prior_fit`).  The captures
of each parameter go through the synthesizer.  Every parameter the person was not captured
in takes the generic head's table unchanged: its displacements are per FAP unit, and a FAP
unit is the model's own FAPU distance / 1024, so the same numbers move a bigger face
proportionally further — the FAPU scaling the MPEG-4 tables are designed around.  Vertex
indices carry over because the fit keeps the generic vertex order.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from adt_synthesis.capture_identity import (IdentityOptions, export_difference, identity_verdict, scan_difference,
                                            still_masks, warn_left_out)
from adt_synthesis.registration import check_topology, read_export, register_export, register_scan
from adt_synthesis.skin_marks import MarkOptions
from adt_synthesis.synthesizer import Capture, SynthesisSettings, synthesize_adt
from headmodel.adt import ADT, TemporalBlock
from fitting.scan.cleaning import UNITS_MM as _UNIT_MM
from headmodel.errors import InputError
from adt_synthesis.prior_family import motion_prior
from fitting.scan.cleaning import load_scan
from headmodel import adt as adt_mod
from headmodel.generic import generic_dir, generic_regions

__all__ = ["personalized_adt", "read_captures", "read_capture", "merge_generic", "EXPORT_SUFFIXES"]

EXPORT_SUFFIXES = (".obj", ".wrl", ".wrz", ".gz", ".off")
# a registered capture scan whose points lie further than this (median, mm) from the
# registered face was not aligned: it is left out of the synthesis instead of being taken
# for motion.  Registered captures on the synthetic subjects: 0.14-0.23 mm; the one rigid
# alignment that failed there (ears put on the cheeks, fixed since): 14.9 mm
MAX_SCAN_TO_FIT_MM = 1.0


def read_captures(subject, neutral) -> dict:
    """{capture file: :func:`read_capture` of it}: every capture of the subject read once and
    checked, exports against the topology of ``neutral`` (the generic head before the fit,
    which keeps its topology; the fitted neutral after), so a bad file is named before any
    work is spent on the others."""
    return {str(c.file): read_capture(c.file, subject.units, neutral) for c in subject.captures}


def read_capture(path, units: str, neutral):
    """("export", Scene in mm) or ("scan", ScanCloud) of one capture file in the declared
    ``units``; InputError naming the file if it cannot be read or an export's topology is
    not that of ``neutral``."""

    path = Path(path)
    unit = _UNIT_MM[units]
    if not (path.suffix.lower() in EXPORT_SUFFIXES or path.name.endswith(".wrl.gz")):
        scan = load_scan(path, units)
        # a PLY/STL of the model's own mesh is an export, whatever its suffix
        if scan.faces is None or len(scan.points) != neutral.node("Face").n_points:
            return "scan", scan
    scene = _scaled(read_export(path), unit)
    check_topology(neutral, scene, path)
    return "export", scene


def personalized_adt(subject, fit, *, settings: SynthesisSettings = SynthesisSettings(), log=print,
                     read: dict | None = None, identity: IdentityOptions = IdentityOptions()):
    """(ADT, metrics) for a subject (subject.manifest.Subject) and its fitted neutral
    (pipeline.build_fit.NeutralFit); ``read``: its captures as :func:`read_captures` gives
    them (read here when None); ``identity``: the check that each capture is of the
    neutral's person (:mod:`adt_synthesis.capture_identity`)."""

    read = read_captures(subject, fit.scene) if read is None else read
    unit = _UNIT_MM[subject.units]
    reference = _reference_export(subject, unit)
    rigid = generic_regions().get("rigid")
    still = still_masks(generic_regions(), fit.scene)
    captures, per_capture = [], {}
    baseline = {}        # the neutral scan registered like a capture, per registration mode
    texture = _neutral_texture(subject, fit) if any(kind == "scan" for kind, _ in read.values()) else None
    for k, c in enumerate(subject.captures):
        t = time.perf_counter()
        if reference is not None and Path(c.file).resolve() == Path(subject.neutral_export).resolve():
            continue
        kind, data = read[str(c.file)]
        reg, how = _register((kind, data), c, fit, unit, reference, rigid, _prior(c, fit), texture,
                             marks=MarkOptions() if subject.marks else None)
        same = (export_difference(fit.scene if reference is None else reference, data, still)
                if how == "export" else scan_difference(reg.metrics))
        other = identity_verdict(same, identity)
        if other and identity.strict:
            raise InputError(f"not the neutral's person: {other} (refused: --strict)", path=c.file)
        if other:
            warn_left_out(Path(c.file).name, other)
        off = other or (_misaligned(reg) if how == "scan" else None)
        if how == "scan" and subject.neutral_scan is not None and off is None:
            reg = _against_baseline(reg, fit, subject, rigid, baseline, texture)
        if off is None:
            captures.append(Capture(c.fap, c.name, float(c.value), reg.points))
        per_capture[Path(c.file).name] = {"kind": how, "fap": c.fap, "name": c.name, "value": c.value,
                                          **reg.metrics, "identity": same, "seconds": time.perf_counter() - t,
                                          **({"left_out": off} if off else {})}
        log(f"  [{k + 1}/{len(subject.captures)}] {Path(c.file).name}: {how}{_flow_words(reg.metrics)}"
            f"{_marks_words(reg.metrics)}"
            + (f" - LEFT OUT: {off}" if off else ""))
    t = time.perf_counter()
    own = synthesize_adt(fit.scene, captures, fit.fapu, settings) if captures else ADT(dict(fit.fapu))
    synth_s = time.perf_counter() - t
    generic_path = generic_dir() / "generic_head.adt"
    if getattr(subject, "temporal", None) is not None:
        from headmodel.temporal import read_temporal_file

        own.temporal = [TemporalBlock(*b) for b in read_temporal_file(subject.temporal).to_blocks()]
    adt, sources = merge_generic(own, generic_path, fit.scene)
    metrics = {"captures": per_capture, "synthesizer_s": synth_s,
               "captures_left_out": sorted(f for f, m in per_capture.items() if "left_out" in m),
               "tables_from_captures": sorted(f"{t.fap}:{t.name}" for t in own.tables),
               "tables_from_generic": sources, "threshold_mm": settings.threshold_mm}
    return adt, metrics


def _flow_words(metrics: dict) -> str:
    """What the texture-flow step did to a capture, for its progress line ('' without it)."""
    f = metrics.get("texture_flow")
    if not f:
        return ""
    if f.get("skipped"):
        return ", texture flow skipped (too sparse)"
    chose = " from the other candidate (the texture agreed better)" if f.get("choice", {}).get("switched") else ""
    if not f["rounds_kept"]:
        return ", texture flow: nothing to follow" + chose
    return f", texture flow {f['rounds_kept']} rounds (slide up to {f['slide_max_mm']:.1f} mm){chose}"


def _marks_words(metrics: dict) -> str:
    """What the skin-marks step did to a capture, for its progress line ('' without it)."""
    m = metrics.get("skin_marks")
    if not m:
        return ""
    matched = max(m["matched"], default=0)
    if not m["rounds_kept"]:
        return f", dots: {matched} of {m['neutral_marks']} matched, none moved"
    return f", dots: {matched} of {m['neutral_marks']} matched, {m['significant'][0]} moved the skin"


def _misaligned(reg) -> str | None:
    """Why a registered scan capture cannot be used (its points far from the registered
    face: the rigid alignment failed), or None."""
    med = (reg.metrics.get("scan_to_fit_mm") or {}).get("median")
    if med is None or med <= MAX_SCAN_TO_FIT_MM:
        return None
    return (f"the scan lies {med:.1f} mm (median) from the registered face, over "
            f"{MAX_SCAN_TO_FIT_MM:g} mm: not aligned to the neutral; its parameter keeps its other "
            "captures or the generic table")


def _prior(c, fit, related: bool = True):
    """The generic motion around capture ``c`` on the fitted neutral: a MotionPrior (the
    parameter's generic Face table at a free amplitude, and with ``related`` the generic
    tables moving the same vertices), or None when the generic head has no such table."""

    path = generic_dir() / "generic_head.adt"
    if not path.is_file():
        return None
    return motion_prior(_generic_adt(path), c.fap, c.name, float(c.value), fit.scene.node("Face").points,
                        fit.fapu, related=related)


_GENERIC_CACHE: dict = {}


def _generic_adt(path):
    """The generic ADT, read once per process (every capture asks for it)."""

    key = (str(path), Path(path).stat().st_mtime_ns)
    if key not in _GENERIC_CACHE:
        _GENERIC_CACHE.clear()
        _GENERIC_CACHE[key] = adt_mod.read(path)
    return _GENERIC_CACHE[key]


def _neutral_texture(subject, fit):
    """The neutral scan when it is coloured and the fit knows its pose (the texture-flow
    step of the capture registration compares each capture's texture with it), else None."""

    if subject.neutral_scan is None or fit.scan_to_model is None:
        return None
    scan = load_scan(subject.neutral_scan, subject.units)
    return scan if scan.colors is not None else None


def _register(capture, c, fit, unit, reference, rigid, prior=None, texture=None, *, marks=None):
    """(Registered, "export" | "scan") of one capture as :func:`read_captures` read it;
    ``texture``: the coloured neutral scan or None (:func:`_neutral_texture`); ``marks``:
    MarkOptions when the subject's skin carries marks (``marks = true``), else None."""
    kind, data = capture
    if kind == "export":
        return register_export(fit.scene, data, c.file, reference), "export"
    if fit.scan_to_model is None:
        guess = np.eye(4)
    else:
        guess = np.asarray(fit.scan_to_model) @ np.diag([1 / unit, 1 / unit, 1 / unit, 1.0])
    return register_scan(fit.scene, data, rigid_mask=rigid, scan_to_model_guess=guess,
                         feature_points=fit.feature_points, prior=prior,
                         vertex_colors=fit.vertex_colors, neutral_texture=texture,
                         marks=marks), "scan"


def _against_baseline(reg, fit, subject, rigid, baseline: dict, texture=None):
    """Scan motion measured against the neutral scan registered the same way, so what the
    registration does to a still face (pulling the fit onto the scan, sliding) cancels
    instead of being taken for expression."""

    mode = reg.metrics.get("registration", "nricp")
    if mode not in baseline:
        unit = _UNIT_MM[subject.units]
        guess = np.asarray(fit.scan_to_model) @ np.diag([1 / unit, 1 / unit, 1 / unit, 1.0])
        scan = texture if texture is not None else load_scan(subject.neutral_scan, subject.units)
        baseline[mode] = register_scan(fit.scene, scan, rigid_mask=rigid, scan_to_model_guess=guess,
                                       feature_points=fit.feature_points, mode=mode,
                                       vertex_colors=fit.vertex_colors, neutral_texture=texture)
    base = baseline[mode]
    meshes = fit.scene.meshes()
    pts = {n: meshes[n].points + (p - base.points[n]) for n, p in reg.points.items()}
    return type(reg)(pts, {**reg.metrics, "against_neutral_scan": True})


def _scaled(scene, unit: float):
    if unit != 1.0:
        for ifs in scene.meshes().values():
            ifs.points = ifs.points * unit
        for node, _, _ in scene.walk():
            if hasattr(node, "center") and hasattr(node, "translation"):
                node.center = node.center * unit
                node.translation = node.translation * unit
    return scene


def _reference_export(subject, unit):
    """The same-topology neutral the exports were made from, if the subject gives one."""
    path = getattr(subject, "neutral_export", None)
    if path is None:
        return None
    if not Path(path).is_file():
        raise InputError("neutral export not found", path=path)
    return _scaled(read_export(path), unit)


def merge_generic(own: ADT, generic_path: Path, scene) -> tuple[ADT, list[str]]:
    """``own`` plus the generic tables for every parameter it lacks; the generic temporal
    blocks where ``own`` has none.  Returns (ADT, ["fap:name" taken from the generic])."""

    if not Path(generic_path).is_file():
        # a model without the generic tables would animate only what was captured, silently
        raise InputError("the generic head's ADT is missing; `make generic-adt` (or `make setup`) "
                         "generates it", path=generic_path)
    generic = adt_mod.read(generic_path)
    have = {(t.fap, t.name) for t in own.tables}
    meshes = scene.meshes()
    taken, tables = [], list(own.tables)
    for t in generic.tables:
        if (t.fap, t.name) in have:
            continue
        if any(m.node not in meshes or (len(m.vertices) and m.vertices.max() >= meshes[m.node].n_points)
               for m in t.meshes):
            continue
        tables.append(t)
        taken.append(f"{t.fap}:{t.name}")
    order = {(t.fap, t.name): i for i, t in enumerate(generic.tables)}
    tables.sort(key=lambda t: (t.fap, order.get((t.fap, t.name), 0)))
    temporal = list(own.temporal) or [TemporalBlock(*b) for b in generic.temporal]
    return ADT(dict(own.fapu), tables, temporal), taken
