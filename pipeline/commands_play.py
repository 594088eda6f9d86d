"""Commands that play FAPs on a model: ``pose``, ``animate``, ``sheet``.

MODEL is a model directory, its ``<name>.wrl`` or ``<name>.adt`` (:mod:`pipeline.model_dir`).
``--values`` syntax: :mod:`pipeline.pose_values`.  ``--frame K`` is a frame number of the
.fap file (normally 0..N-1).

The contact sheet shows every parameter table of the ADT at its minimum and maximum, beside
the neutral face.  The extremes are the table's outer interval borders, the range the model
was defined over (past them the motion is extrapolated); a table with only Transform blocks
has no borders and uses the FAP's usable range from the FAP table (Greta's slider range),
else ±1024 FAP units.  Visemes and expressions run over their intensity range 0..63.  Where
the range starts at 0 the first tile after the neutral shows half the maximum instead of a
second neutral (:mod:`pipeline.sheet_ranges`).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import typer

from headmodel.errors import InputError
from headmodel.stop_request import raise_if_stop_requested
from pipeline.cli import app, log, warn
from pipeline.output_check import check_backend, check_output_dir, check_output_file

VIEWS = ("front", "three_quarter", "side")
_MISSING = ("hold", "default", "zero")


def _check_choice(name: str, value: str, choices) -> None:
    if value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}, got {value!r}")


def _read_stream(fap_file: Path, missing: str = "hold"):
    from headmodel.formats import fap

    _check_choice("--missing", missing, _MISSING)
    return fap.read(fap_file, missing=missing)


@app.command()
def pose(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl or <name>.adt"),
    output: Path = typer.Option(..., "-o", "--output", help="the posed model (.wrl)"),
    values: list[str] = typer.Option([], "--values", help="e.g. open_jaw=512,viseme=aa:ih:32,"
                                     "expression=joy:40 (repeatable)"),
    fap_file: Path = typer.Option(None, "--fap", help="take the values from a .fap stream"),
    frame: int = typer.Option(None, "--frame", help="frame number in --fap (default: the first)"),
) -> None:
    """The model deformed by FAP values, written as VRML 97."""
    from headmodel.adt_eval import compile_adt
    from headmodel.formats import vrml97
    from pipeline.model_dir import load_model
    from pipeline.pose_values import frame_values, merge_values, parse_values, range_warnings

    if not output.name.lower().endswith(".wrl"):
        raise InputError("-o must name a .wrl file", path=output)
    check_output_file(output)
    if fap_file is None and frame is not None:
        raise InputError("--frame needs --fap")
    if fap_file is None and not values:
        raise InputError("give --values NAME=VALUE,... or --fap FILE [--frame K]")
    parsed = parse_values(values)
    base = None
    if fap_file is not None:
        stream = _read_stream(fap_file)
        base = frame_values(stream, _row(stream, frame, fap_file))
    scene, adt, base_dir, _ = load_model(model)
    merged = merge_values(base, parsed)
    for msg in range_warnings(merged.low):
        warn(msg)
    posed = compile_adt(adt, scene).apply(scene, merged)
    _rebase_textures(posed, base_dir, output.parent)
    vrml97.write(posed, output)
    log(f"wrote {output}")


_URL_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def _rebase_textures(scene, base_dir: Path, out_dir: Path) -> None:
    """Texture urls relative to the model folder, rewritten relative to ``out_dir``, so the
    posed scene written there still finds its images (absolute urls and urls with a scheme
    do not depend on where the file lies)."""
    for shape, _ in scene.shapes():
        app_ = shape.appearance
        url = app_.texture_url if app_ is not None else None
        if not url or os.path.isabs(url) or _URL_SCHEME.match(url):
            continue
        target = os.path.abspath(os.path.join(base_dir, url))
        app_.texture_url = Path(os.path.relpath(target, os.path.abspath(out_dir))).as_posix()


def _row(stream, frame: int | None, path: Path) -> int:
    if stream.n_frames == 0:
        raise InputError("the FAP stream has no frames", path=path)
    k = stream.first_frame if frame is None else frame
    last = stream.first_frame + stream.n_frames - 1
    if not stream.first_frame <= k <= last:
        raise InputError(f"--frame {k} is out of range: the stream has frames "
                         f"{stream.first_frame}..{last}", path=path)
    return k - stream.first_frame


@app.command()
def animate(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl or <name>.adt"),
    fap_file: Path = typer.Option(None, "--fap", help="the .fap stream to play"),
    script: Path = typer.Option(None, "--script", help="or a high-level script (pipeline/script.py), "
                                "played in this model's own timing; its stream is saved as OUT.fap"),
    output: str = typer.Option(..., "-o", "--output", help="OUT.mp4, or DIR/ for PNG frames"),
    view: str = typer.Option("front", "--view", help="front | three_quarter | side"),
    size: str = typer.Option("256", "--size", help="N or WxH pixels (mp4: rounded up to even)"),
    backend: str = typer.Option("auto", "--backend", help="auto | numpy | open3d"),
    missing: str = typer.Option("hold", "--missing", help="untransmitted FAPs: hold | default | zero"),
    arkit_csv: Path = typer.Option(None, "--arkit-csv", help="or a Live Link Face CSV take (ARKit weights, "
                                   "docs/arkit_mapping.md)"),
) -> None:
    """Play a FAP stream (or a script, or an ARKit take) on a model at the stream's frame rate: an mp4 or PNG frames."""
    from headmodel.formats import fap
    from pipeline.model_dir import load_model
    from pipeline.player import Player, output_kind, parse_size, write_mp4, write_png_dir
    from pipeline.pose_values import frame_values

    _check_choice("--view", view, VIEWS)
    check_backend(backend)
    out = Path(output)
    kind = output_kind(out, output)
    w, h = parse_size(size)
    if kind == "mp4":
        w, h = w + w % 2, h + h % 2         # yuv420p needs even sides
    if sum(x is not None for x in (fap_file, script, arkit_csv)) != 1:
        raise InputError("give exactly one of --fap F.fap, --script S.txt or --arkit-csv TAKE.csv")
    if kind == "mp4":
        check_output_file(out, (".mp4",))
    else:
        check_output_dir(out)
    fap_out = None
    if script is not None:
        fap_out = check_output_file(out.with_suffix(".fap") if kind == "mp4"
                                    else out.parent / f"{out.name}.fap")
    scene, adt, base_dir, name = load_model(model)
    if script is not None:
        stream = script_stream(script, adt, name)
    elif arkit_csv is not None:
        from headmodel.formats import arkit_csv as take

        stream = take.take_stream(take.read(arkit_csv))
    else:
        stream = _read_stream(fap_file, missing)
    if stream.n_frames == 0:
        raise InputError("the FAP stream has no frames", path=fap_file or script or arkit_csv)
    player = Player(scene, adt, view, (w, h), backend=backend, base_dir=base_dir)
    frames = (player.render(frame_values(stream, i)) for i in _progress(stream, name))
    if kind == "mp4":
        n = write_mp4(frames, out, stream.fps)
    else:
        n = write_png_dir(frames, out)
    log(f"wrote {out}{'/' if kind == 'png' else ''} ({n} frames)")
    if fap_out is not None:
        # only now: a render cut short must not leave a new stream beside the old video
        fap.write(stream, fap_out)
        log(f"wrote {fap_out}")


def script_stream(script: Path, adt, name: str):
    """The script's FAP stream for this model, its warnings printed."""
    from headmodel.temporal import TemporalParameters
    from pipeline.script import read_script, script_warnings
    from pipeline.script_stream import script_to_stream

    try:
        temporal = TemporalParameters.from_blocks(adt.temporal)
    except ValueError as e:
        raise InputError(f"the model's TEMPORAL blocks: {e}") from None
    sc = read_script(script)
    for msg in script_warnings(sc, script):
        warn(msg)
    return script_to_stream(sc, temporal, name=name)


def _progress(stream, name: str):
    """Row indices 0..N-1 with a rich progress bar on stderr."""
    clock = lambda i: f"t={(i + 1) / stream.fps:6.2f} s"
    yield from _bar(range(stream.n_frames), stream.n_frames,
                    f"{name}: {stream.name or 'stream'} @ {stream.fps:g} fps", clock)


def _bar(items, total: int, description: str, clock=lambda i: ""):
    """``items`` passed through, with a rich progress bar on stderr."""
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[clock]}"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=Console(stderr=True)) as progress:
        task = progress.add_task(description, total=total, clock="")
        for i, item in enumerate(items):
            raise_if_stop_requested()           # a stop whose exception Python swallowed
            yield item
            progress.update(task, advance=1, clock=clock(i))


def contact_sheet_image(scene, adt, *, base_dir=None, backend: str = "auto", view: str = "front",
                        size=(160, 160), per_row: int = 4, progress=None):
    """(H, W, 3) uint8 sheet: per ADT table a group of 3 tiles (neutral, minimum, maximum,
    rule in pipeline.sheet_ranges), ``per_row`` groups a row (the 86 tables of a full model
    make 22 rows of 12 tiles, a page to look at rather than a strip to scroll), each tile
    ``size`` = (width, height) and framed on the Face.  ``progress(items, total)`` may wrap
    the loop over the tables (a progress bar)."""
    from headmodel.render import contact_sheet
    from pipeline.player import Player
    from pipeline.pose_values import merge_values
    from pipeline.sheet_ranges import table_extremes

    extremes = table_extremes(adt)
    per_row = max(1, min(int(per_row), len(extremes)))
    player = Player(scene, adt, view, size, backend=backend, base_dir=base_dir, frame_on="Face")
    neutral = player.render(merge_values(None, {}))
    images, labels = [], []
    for label, lo, hi in (progress(extremes, len(extremes)) if progress else extremes):
        images += [neutral, player.render(lo[1]), player.render(hi[1])]
        labels += ["neutral", f"{label} = {lo[0]:g}", f"{label} = {hi[0]:g}"]
    return contact_sheet(images, labels, cols=3 * per_row, fit_labels=True)


@app.command()
def sheet(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl or <name>.adt"),
    output: Path = typer.Option(..., "-o", "--output", help="the contact sheet (.png)"),
    view: str = typer.Option("front", "--view", help="front | three_quarter | side"),
    size: str = typer.Option("160", "--size", help="N or WxH pixels per tile"),
    per_row: int = typer.Option(4, "--per-row", min=1, help="parameters (neutral, min, max) per row"),
    backend: str = typer.Option("auto", "--backend", help="auto | numpy | open3d"),
) -> None:
    """Every parameter of the model's ADT at its minimum and maximum, beside the neutral."""
    from headmodel.render import save_png
    from pipeline.model_dir import load_model
    from pipeline.player import parse_size

    _check_choice("--view", view, VIEWS)
    check_backend(backend)
    if output.suffix.lower() != ".png":
        raise InputError("-o must name a .png file", path=output)
    check_output_file(output)
    tile = parse_size(size)
    scene, adt, base_dir, name = load_model(model)
    if not adt.tables:
        raise InputError("the model's ADT defines no parameters", path=model)
    bar = lambda items, total: _bar(items, total, f"{name}: contact sheet")
    save_png(output, contact_sheet_image(scene, adt, base_dir=base_dir, backend=backend, view=view,
                                         size=tile, per_row=per_row, progress=bar))
    log(f"wrote {output}")
