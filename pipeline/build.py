"""``headforge fit`` and ``headforge build``: a subject directory in, a model directory out.

Data flow (DESIGN.md): manifest -> fit -> register -> synthesize -> write -> report.  The
whole output is assembled in a temporary folder beside OUT and swapped in at the end, so an
interrupted run leaves the last good model in place.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
import shutil
from adt_synthesis.capture_identity import IdentityOptions
from adt_synthesis.personalize import personalized_adt, read_captures
from headmodel import adt as adt_mod
from headmodel.atomic import atomic_dir, atomic_write_text
from headmodel.fdt import write_fdt
from headmodel.generic import load_generic_head
from pipeline.build_fit import fit_neutral, write_neutral
from pipeline.output_check import check_backend, check_model_dir, kept_files
from pipeline.report import write_report
from pipeline.subject_units import resolve_auto_units
from subject.manifest import read_manifest

__all__ = ["fit_subject", "build_subject"]


def _subject(subject_dir: Path):
    subject_dir = Path(subject_dir)
    manifest = subject_dir / "subject.toml" if subject_dir.is_dir() else subject_dir
    if not manifest.is_file():
        raise InputError("no subject.toml here (expected a subject directory)", path=subject_dir)
    return read_manifest(manifest)


def _check_output(out: Path, backend: str) -> None:
    """Before a minute of work: OUT can be written (and is not a folder of the user's own
    that the swap would sweep away), the renderer exists."""

    check_model_dir(out)
    check_backend(backend)


def _carry_kept(out: Path, tmp: Path, log) -> None:
    """Copy what the old model folder holds besides a build's own files into the new one
    (copied, not moved: until the swap the old folder stays whole)."""

    kept = [p for p in kept_files(out) if not (tmp / p.name).exists()] if Path(out).is_dir() else []
    for p in kept:
        if p.is_symlink():                    # a link to a dataset stays a link, not a copy
            os.symlink(os.readlink(p), tmp / p.name)
        elif p.is_dir():
            shutil.copytree(p, tmp / p.name, symlinks=True)
        else:
            shutil.copy2(p, tmp / p.name)
    if kept:
        log(f"kept {len(kept)} of your files in {out}: {', '.join(p.name for p in kept)}")


def _read_captures(subject, log) -> dict:
    """Every capture read (and checked) before the fit, so a truncated export or an
    unreadable scan is named in seconds, not after a minute of fitting; the registration
    then uses what was read here (:func:`adt_synthesis.personalize.read_captures`, exports
    against the generic head's topology, which the fit keeps)."""

    read = read_captures(subject, load_generic_head()[0])
    if read:
        log(f"read {len(read)} capture files")
    return read


def fit_subject(subject_dir: Path, out: Path, *, backend: str = "auto", log=print) -> dict:
    """Neutral only: OUT/<name>.wrl, its textures, previews and metrics.json."""

    subject = _subject(subject_dir)
    _check_output(out, backend)
    t0 = time.perf_counter()
    fit = fit_neutral(subject, log, refusal_png=out / "fit_failed.png")
    with atomic_dir(out) as tmp:
        write_neutral(fit, subject.name, tmp, backend=backend)
        metrics = _metrics(subject, fit, {}, time.perf_counter() - t0)
        _write_json(tmp / "metrics.json", metrics)
        _carry_kept(out, tmp, log)
    log(f"wrote {out}/{subject.name}.wrl")
    return metrics


def build_subject(subject_dir: Path, out: Path, *, backend: str = "auto", log=print, strict: bool = False) -> dict:
    """The whole personalized model directory of DESIGN.md.  ``strict``: a capture that is
    not of the neutral's person is refused instead of left out with a warning."""

    subject = resolve_auto_units(_subject(subject_dir), log)
    _check_output(out, backend)
    read = _read_captures(subject, log)
    t0 = time.perf_counter()
    fit = fit_neutral(subject, log, refusal_png=out / "fit_failed.png")
    log(f"registering {len(subject.captures)} expression captures")
    adt, synth_metrics = personalized_adt(subject, fit, log=log, read=read,
                                          identity=IdentityOptions(strict=strict))
    with atomic_dir(out) as tmp:
        write_neutral(fit, subject.name, tmp, backend=backend)
        adt_mod.write(adt, tmp / f"{subject.name}.adt")
        write_fdt(adt, fit.scene, tmp / f"{subject.name}.fdt.wrl")
        metrics = _metrics(subject, fit, synth_metrics, time.perf_counter() - t0)
        _write_json(tmp / "metrics.json", metrics)
        log("writing report.html")
        write_report(tmp, subject.name, fit.scene, adt, metrics, backend=backend)
        _carry_kept(out, tmp, log)
    log(f"wrote {out}/ ({subject.name}.wrl, .adt, .fdt.wrl, metrics.json, report.html)")
    return metrics


def _metrics(subject, fit, synth: dict, seconds: float) -> dict:
    out = {"subject": subject.name, "declared_unit": subject.units,
           "neutral": "scan" if subject.neutral_scan is not None else "photos",
           "fapu_mm": fit.fapu, **fit.metrics}
    if fit.scan_to_model is not None:
        out["scan_to_model"] = np.asarray(fit.scan_to_model).tolist()
    if synth:
        out["synthesis"] = synth
    out["total_s"] = seconds
    return out


def _write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(_jsonable(data), indent=1) + "\n")


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x
