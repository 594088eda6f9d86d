"""``headforge view``: the model in a web page (three.js, morph targets on the GPU).

``headforge view MODEL -o DIR`` writes a self-contained folder whose ``index.html`` opens
from file:// (pipeline/viewer/page.py); ``--serve`` serves it on 127.0.0.1 (a temporary
folder when no ``-o``) until Ctrl-C or ``--seconds``.  ``--fap`` / ``--script`` put streams
beside the page: ``index.html#fap=talk.fap`` plays one.  docs/viewer.md.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app, log, warn
from pipeline.output_check import check_output_dir


def model_glb(model: Path):
    """(glb bytes, viewer meta, name, model) for a model directory / .wrl / .adt, or an
    exported .glb (as it is; no feature points then).  ``model`` is (scene, adt) or None."""
    from headmodel.feature_points import read_feature_points
    from headmodel.formats.gltf import build_glb
    from pipeline.model_dir import load_model
    from pipeline.viewer import viewer_meta

    if model.suffix.lower() == ".glb":
        try:
            data = model.read_bytes()
        except OSError as e:
            raise InputError(f"cannot read ({e.strerror})", path=model) from None
        if data[:4] != b"glTF":
            raise InputError("not a binary glTF file (no 'glTF' magic)", path=model)
        return data, viewer_meta(None), model.stem, None
    scene, adt, base_dir, name = load_model(model)
    fp_path = Path(base_dir) / "feature_points.json"
    points = {}
    if fp_path.is_file():
        try:
            points = read_feature_points(fp_path)
        except ValueError as e:
            warn(f"{fp_path}: {e}; no feature-point overlay")
    try:
        data = build_glb(scene, adt, base_dir=base_dir)
    except ValueError as e:
        raise InputError(f"cannot export the model: {e}", path=model) from None
    return data, viewer_meta(scene, points), name, (scene, adt)


def script_fap_converter(adt, name: str):
    """script text -> .fap text in this model's timing (the server's POST /script)."""
    from headmodel.formats.fap import format_stream
    from headmodel.temporal import TemporalParameters
    from pipeline.script import parse_script
    from pipeline.script_stream import script_to_stream

    def convert(text: str) -> str:
        temporal = TemporalParameters.from_blocks(adt.temporal)
        return format_stream(script_to_stream(parse_script(text, "script"), temporal, name=name))
    return convert


def _fap_streams(fap_files: list[Path]) -> list:
    """[(file name, bytes)] of .fap files, each read first (InputError naming it when bad)."""
    from headmodel.formats import fap

    out = []
    for f in fap_files:
        stream = fap.read(f)
        if not stream.n_frames:
            raise InputError("the FAP stream has no frames", path=f)
        out.append((f.name, f.read_bytes()))
    return out


def _script_streams(scripts: list[Path], model) -> list:
    from headmodel.formats import fap
    from pipeline.commands_play import script_stream

    out = []
    for s in scripts:
        if model is None:
            raise InputError("--script needs the model's TEMPORAL blocks: give the model folder, not a .glb",
                             path=s)
        out.append((s.stem + ".fap", fap.format_stream(script_stream(s, model[1], s.stem)).encode("utf-8")))
    return out


@app.command()
def view(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl, <name>.adt or an exported .glb"),
    output: Path = typer.Option(None, "-o", "--output", help="the viewer folder to write (index.html ...)"),
    fap_file: list[Path] = typer.Option([], "--fap", help="a .fap stream to put beside the page (repeatable)"),
    script: list[Path] = typer.Option([], "--script", help="a script, as a .fap in this model's timing (repeatable)"),
    serve: bool = typer.Option(False, "--serve", help="serve the page on 127.0.0.1 until Ctrl-C"),
    port: int = typer.Option(0, "--port", help="with --serve: the port (0: any free one)"),
    seconds: float = typer.Option(0.0, "--seconds", help="with --serve: stop after this many seconds (0: never)"),
) -> None:
    """A web page of the model: FAP sliders, visemes, expressions, .fap playback; opens from file://."""
    from pipeline.viewer import PAGE_FILES, ViewerOptions, ViewerServer, write_viewer

    if output is None and not serve:
        raise InputError("give -o DIR (the viewer folder) or --serve")
    if not 0 <= port <= 65535:
        raise InputError(f"--port must be 0..65535, got {port}")
    if output is not None:
        check_output_dir(output)
        visible = [p for p in output.iterdir() if not p.name.startswith(".")] if output.is_dir() else []
        if visible and not (output / "model.js").is_file():
            raise InputError("the folder holds other files and is not a viewer folder; "
                             "the viewer replaces its folder whole", path=output)
    names = [f.name for f in fap_file] + [s.stem + ".fap" for s in script]
    if len(set(names)) != len(names) or set(names) & set(PAGE_FILES):
        raise InputError(f"the streams would be written under clashing names: {', '.join(names)}")
    t0 = time.perf_counter()
    faps = _fap_streams(list(fap_file))
    glb, meta, name, loaded = model_glb(model)
    streams = tuple(faps + _script_streams(list(script), loaded))
    with tempfile.TemporaryDirectory(prefix="headforge-view-") as scratch:
        out = output if output is not None else Path(scratch) / "viewer"
        sizes = write_viewer(out, name, glb, meta, options=ViewerOptions(streams=streams))
        log(f"wrote {out}/index.html ({sum(sizes.values()) / 1e6:.2f} MB in {len(sizes)} files, "
            f"{time.perf_counter() - t0:.1f} s)")
        if not serve:
            return
        convert = script_fap_converter(loaded[1], name) if loaded is not None else None
        try:
            server = ViewerServer(out, port=port, script_to_fap=convert)
        except OSError as e:
            raise InputError(f"--port {port}: cannot listen on 127.0.0.1 ({e.strerror})") from None
        with server:
            log(f"serving {server.url} (Ctrl-C stops)")
            try:
                deadline = time.monotonic() + seconds if seconds > 0 else None
                while deadline is None or time.monotonic() < deadline:
                    time.sleep(0.2)
            except KeyboardInterrupt:
                pass
