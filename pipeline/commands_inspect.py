"""``headforge inspect SCAN -o inspect.png``: what the project sees in a scan before any fit."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from pipeline.cli import app, log
from pipeline.output_check import check_output_file


@app.command()
def inspect(
    scan: Path = typer.Argument(..., help="a scan file (PLY, OBJ, STL, OFF, PCD, XYZ)"),
    output: Path = typer.Option(..., "-o", "--output", help="the picture to write (.png)"),
    units: str = typer.Option("auto", "--units", help="auto (from the head's size) | mm | cm | dm | m | in"),
    landmarks: Path = typer.Option(None, "--landmarks", help="landmarks.json in the scan's frame (optional)"),
) -> None:
    """The unit, frame, head cut, profile features and face coverage found in a scan; the
    summary as JSON on stdout, the picture to OUTPUT."""
    from fitting.scan.cleaning import load_scan
    from fitting.scan.inspect import inspection_lines, write_inspection
    from headmodel.errors import InputError
    from headmodel.generic import load_generic_head
    from pipeline.landmark_orders import read_landmarks

    check_output_file(output, (".png",))
    loaded = load_scan(scan, units)
    lm = read_landmarks(landmarks) if landmarks else None
    scene, fps = load_generic_head()
    try:
        summary = write_inspection(output, loaded, scene, fps, lm, title=f"headforge inspect {scan.name}")
    except InputError as e:
        raise InputError(str(e), path=scan) from None
    for line in inspection_lines(summary):
        log(line)
    log(f"wrote {output}")
    typer.echo(json.dumps(summary, indent=1))
