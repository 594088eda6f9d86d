"""``headforge export``: the model for engines and DCC tools, format from the extension.

- ``.glb``: glTF 2.0 binary, one morph target per ADT interval, Transform tables as node
  rotations (:mod:`headmodel.formats.gltf`); ``--fap`` / ``--script`` add the stream as an
  animation clip.
- ``.usda`` / ``.usdc`` / ``.usdz``: USD, a UsdSkel BlendShape per table with inbetweens
  at the interior borders, rigid parts bound to a skeleton (:mod:`headmodel.formats.usd`).

``--arkit`` adds the 52 ARKit blend shapes as FAP combinations (docs/arkit_mapping.md).
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app, log, warn
from pipeline.output_check import check_output_file

SUFFIXES = (".glb", ".usda", ".usdc", ".usdz")


@app.command()
def export(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl or <name>.adt"),
    output: Path = typer.Option(..., "-o", "--output", help="OUT.glb, OUT.usda, OUT.usdc or OUT.usdz"),
    fap_file: Path = typer.Option(None, "--fap", help="a .fap stream to add as an animation"),
    script: Path = typer.Option(None, "--script", help="or a script (pipeline/script.py) played in "
                                "this model's own timing"),
    arkit_csv: Path = typer.Option(None, "--arkit-csv", help="or a Live Link Face CSV take as the animation"),
    arkit: bool = typer.Option(False, "--arkit", help="add the 52 ARKit blend shapes"),
    sparse: str = typer.Option("auto", "--sparse", help="glb morph targets: auto | always | never"),
) -> None:
    """The model as glTF 2.0 (morph targets) or USD (blend shapes with inbetweens)."""
    from headmodel.formats import fap
    from pipeline.commands_play import script_stream
    from pipeline.model_dir import load_model

    check_output_file(output, SUFFIXES)
    kind = output.suffix.lower()
    if sum(x is not None for x in (fap_file, script, arkit_csv)) > 1:
        raise InputError("give at most one of --fap F.fap, --script S.txt or --arkit-csv TAKE.csv")
    if sparse not in ("auto", "always", "never"):
        raise InputError(f"--sparse must be one of auto, always, never, got {sparse!r}")
    if sparse != "auto" and kind != ".glb":
        warn("--sparse applies to .glb only; ignored")
    scene, adt, base_dir, name = load_model(model)
    stream = None
    if script is not None:
        stream = script_stream(script, adt, name)
    elif fap_file is not None:
        stream = fap.read(fap_file)
    elif arkit_csv is not None:
        from headmodel.formats import arkit_csv as take

        stream = take.take_stream(take.read(arkit_csv))
    if stream is not None and stream.n_frames == 0:
        raise InputError("the FAP stream has no frames", path=fap_file or script or arkit_csv)
    t0 = time.perf_counter()
    extra = _arkit_targets(scene, adt) if arkit else ()
    try:
        if kind == ".glb":
            from headmodel.formats.gltf import GlbOptions, write_glb

            size = write_glb(output, scene, adt, base_dir=base_dir, stream=stream,
                             options=GlbOptions(sparse=sparse, extra_targets=extra,
                                                animation_name=(stream.name or "fap") if stream else "fap"))
        else:
            from headmodel.formats.usd import UsdOptions, write_usd

            size = write_usd(output, scene, adt, base_dir=base_dir, stream=stream,
                             options=UsdOptions(extra_targets=extra))
    except ValueError as e:
        raise InputError(f"cannot export: {e}", path=output) from None
    frames = f", {stream.n_frames} frames at {stream.fps:g} fps" if stream is not None else ""
    log(f"wrote {output} ({size / 1e6:.2f} MB{frames}, {time.perf_counter() - t0:.1f} s)")


def _arkit_targets(scene, adt) -> tuple:
    from headmodel.arkit import arkit_targets

    return tuple(arkit_targets(scene, adt))


def read_glb_scene(path: Path):
    """The neutral Scene of an exported .glb, its embedded images unpacked into a scratch
    folder that lives as long as the process (the renderer reads textures from files)."""
    import atexit
    import shutil
    import tempfile

    from headmodel.formats import gltf_read

    scratch = tempfile.mkdtemp(prefix="headforge-glb-")
    atexit.register(shutil.rmtree, scratch, ignore_errors=True)
    return gltf_read.read_scene(path, image_dir=scratch)
