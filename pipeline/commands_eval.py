"""``headforge evaluate OUT --truth GT``: a fitted model against a synthetic subject's truth."""

from __future__ import annotations

from pathlib import Path

import typer

from pipeline.cli import app, warn
from pipeline.commands_model import find_model_file
from pipeline.output_check import check_backend, check_output_file

# report key -> what the summary calls it, and what a reader needs to know to read the number
SUMMARY = (("face_vertex_error_mm", "Face per-vertex error", ""), ("face_fit_to_truth_mm", "fit -> truth", ""),
           ("face_truth_to_fit_mm", "truth -> fit", ""), ("face_normal_deviation_deg", "normal deviation", ""),
           ("feature_point_error_stats_mm", "feature points", ""),
           ("scan_placement_error_mm", "scan placement",
            "fit's scan_to_model vs the true pose, after matching the two model frames on the face"),
           ("model_frame_offset_mm", "model frame offset",
            "where the fit's frame convention puts the head vs the truth's frame: not an error"),
           ("scan_to_fit_mm", "scan -> fit", ""))
# without a shared topology the frames cannot be matched: the raw number, said for what it is
RAW_PLACEMENT = ("scan_to_model_error_mm", "scan placement, raw",
                 "fit's scan_to_model vs the true pose; includes the offset between the fit's "
                 "model-frame convention and the truth's frame (docs/README.md)")


@app.command()
def evaluate(
    model: Path = typer.Argument(..., help="a model directory (<name>.wrl, metrics.json) or its .wrl"),
    truth: Path = typer.Option(..., "--truth", help="the subject's truth/ folder (see synth/TRUTH.md)"),
    output: Path = typer.Option(None, "-o", "--output", help="report JSON (default: MODEL/evaluation.json)"),
    scan: Path = typer.Option(None, "--scan", help="scan file for scan-to-fit (default: the truth's scan)"),
    heatmap: bool = typer.Option(True, "--heatmap/--no-heatmap", help="write <report>_heatmap.png"),
    backend: str = typer.Option("auto", "--backend", help="heat-map renderer: auto | numpy | open3d"),
    alignment: str = typer.Option("auto", "--alignment", help="auto | scan (compare in the scan frame) | rigid (face Procrustes) | none"),
) -> None:
    """Fitted versus ground truth: per-vertex, surface, normal, feature-point and scan errors."""
    from pipeline import evaluate as ev

    check_backend(backend)
    wrl = find_model_file(model)
    if output is None:
        output = (model if model.is_dir() else model.parent) / "evaluation.json"
    check_output_file(output, (".json",))
    picture = output.with_name(output.stem + "_heatmap.png") if heatmap else None
    if picture is not None:
        check_output_file(picture, (".png",))
    report = ev.evaluate(wrl, truth, scan=scan, heatmap=picture, backend=backend, alignment=alignment)
    ev.write_report(report, output)
    for message in report.get("warnings", ()):
        warn(message)
    rows = list(SUMMARY)
    if "scan_placement_error_mm" not in report:
        rows.insert(5, RAW_PLACEMENT)
    for key, label, note in rows:
        s = report.get(key)
        if s and s.get("n"):
            unit = "deg" if key.endswith("_deg") else "mm"
            typer.echo(f"{label:>22}: median {s['median']:.3f} {unit}, p95 {s['p95']:.3f}, max {s['max']:.3f}"
                       + (f"  ({note})" if note else ""))
    typer.echo(f"wrote {output}" + (f" and {picture}" if picture else ""))
