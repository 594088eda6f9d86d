"""``headforge evaluate OUT --truth GT``: a fitted model against a synthetic subject's truth."""

from __future__ import annotations

from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app

# report key -> what the one-line summary calls it
SUMMARY = (("face_vertex_error_mm", "Face per-vertex error"), ("face_fit_to_truth_mm", "fit -> truth"),
           ("face_truth_to_fit_mm", "truth -> fit"), ("face_normal_deviation_deg", "normal deviation"),
           ("feature_point_error_stats_mm", "feature points"), ("scan_to_model_error_mm", "scan_to_model"),
           ("scan_to_fit_mm", "scan -> fit"))


@app.command()
def evaluate(
    model: Path = typer.Argument(..., help="a model directory (<name>.wrl, metrics.json) or its .wrl"),
    truth: Path = typer.Option(..., "--truth", help="the subject's truth/ folder (see pipeline/synth/TRUTH.md)"),
    output: Path = typer.Option(None, "-o", "--output", help="report JSON (default: MODEL/evaluation.json)"),
    scan: Path = typer.Option(None, "--scan", help="scan file for scan-to-fit (default: the truth's scan)"),
    heatmap: bool = typer.Option(True, "--heatmap/--no-heatmap", help="write <report>_heatmap.png"),
    backend: str = typer.Option("auto", "--backend", help="heat-map renderer: auto | numpy | open3d"),
    alignment: str = typer.Option("auto", "--alignment", help="auto | scan (compare in the scan frame) | rigid (face Procrustes) | none"),
) -> None:
    """Fitted versus ground truth: per-vertex, surface, normal, feature-point and scan errors."""
    from pipeline import evaluate as ev

    if backend not in ("auto", "numpy", "open3d"):
        raise InputError(f"--backend must be auto, numpy or open3d, got {backend!r}")
    if output is None:
        output = (model if model.is_dir() else model.parent) / "evaluation.json"
    if output.suffix.lower() != ".json":
        raise InputError("the report must be a .json file", path=output)
    picture = output.with_name(output.stem + "_heatmap.png") if heatmap else None
    report = ev.evaluate(model, truth, scan=scan, heatmap=picture, backend=backend, alignment=alignment)
    ev.write_report(report, output)
    for key, label in SUMMARY:
        s = report.get(key)
        if s and s.get("n"):
            unit = "deg" if key.endswith("_deg") else "mm"
            typer.echo(f"{label:>22}: median {s['median']:.3f} {unit}, p95 {s['p95']:.3f}, max {s['max']:.3f}")
    typer.echo(f"wrote {output}" + (f" and {picture}" if picture else ""))
