"""Commands that make models: ``fit``, ``build``, ``batch``, ``demo``."""

from __future__ import annotations

from pathlib import Path

import typer

from headmodel.errors import InputError
from headmodel.resources import package_data_dir
from pipeline.cli import app, log

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")
DEMO_SCRIPT = """# the demo: an expression, speech, a blink and a nod, in this model's own timing
duration 6 s
joy 0.8 from 0.5 s for 2.5 s
visemes from 3.2 s: PP 0.15 aa 0.25 ou 0.2 E 0.2 sil 0.2
blink at 1.8 s
blinks
nod at 4.6 s
"""
# the visual text-to-speech of the demo (headforge say), bookmarks in the model's own timing
DEMO_SAY = "Hello, <joy 0.8 for 2 s> I am a personalized talking head. <blink> Pleased to meet you! <nod>"


@app.command()
def fit(subject: Path = typer.Argument(..., help="subject directory (with subject.toml)"),
        output: Path = typer.Option(..., "-o", "--output", help="model directory to write"),
        backend: str = typer.Option("auto", help="renderer for previews: auto, numpy, open3d")) -> None:
    """Neutral only: the generic head fitted to the subject's scan or photos."""
    from pipeline.build import fit_subject

    fit_subject(subject, output, backend=backend, log=log)


@app.command()
def build(subject: Path = typer.Argument(..., help="subject directory (with subject.toml)"),
          output: Path = typer.Option(..., "-o", "--output", help="model directory to write"),
          backend: str = typer.Option("auto", help="renderer for previews: auto, numpy, open3d"),
          strict: bool = typer.Option(False, "--strict", help="refuse a capture that is not of the neutral's "
                                                              "person (default: leave it out, warn)")) -> None:
    """The whole personalized model: <name>.wrl, .adt, .fdt.wrl, metrics.json, report.html."""
    from pipeline.build import build_subject

    build_subject(subject, output, backend=backend, log=log, strict=strict)


@app.command()
def batch(root: Path = typer.Argument(..., help="folder of subject directories"),
          output: Path = typer.Option(..., "-o", "--output", help="folder for the models"),
          fit_only: bool = typer.Option(False, "--fit-only", help="neutral fits only"),
          workers: int = typer.Option(None, min=1, help="local Dask workers (default: one per core)"),
          evaluate: bool = typer.Option(True, help="evaluate subjects that have truth/"),
          connect_timeout: float = typer.Option(5.0, "--connect-timeout", min=0.1,
                                                help="seconds to reach DASK_SCHEDULER_ADDRESS")) -> None:
    """Many subjects on Dask (local cluster unless DASK_SCHEDULER_ADDRESS is set)."""
    from pipeline.batch import run_batch

    rows = run_batch(root, output, mode="fit" if fit_only else "build", workers=workers,
                     evaluate=evaluate, log=log, connect_timeout_s=connect_timeout)
    failed = [r for r in rows if not r["ok"]]
    log(f"{len(rows) - len(failed)} of {len(rows)} subjects done; summary in {output}/summary.json")
    if failed:
        raise typer.Exit(1)


@app.command()
def demo(output: Path = typer.Option(Path("out/demo"), "-o", "--output", help="demo folder"),
         subject: Path = typer.Option(EXAMPLE, help="subject to build"),
         size: int = typer.Option(384, help="video frame size in pixels"),
         backend: str = typer.Option("auto", help="renderer: auto, numpy, open3d")) -> None:
    """The main job on the example subject: build its model, then animate it."""
    from pipeline.build import build_subject
    from pipeline.commands_say import say_to_files
    from pipeline.demo import animate_script

    if not (subject / "subject.toml").is_file():
        raise InputError("example subject missing (expected subject.toml)", path=subject)
    model = output / "model"
    build_subject(subject, model, backend=backend, log=log)
    video = animate_script(model, DEMO_SCRIPT, output / "demo.mp4", size=size, backend=backend, log=log)
    talk = say_to_files(model, DEMO_SAY, output / "say.mp4", size=(size, size), backend=backend)
    log(f"demo done: {model}/report.html, {video} and {talk}")
