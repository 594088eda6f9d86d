"""Commands on a single model: ``show``, ``demo``."""

from __future__ import annotations

from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app
from pipeline.output_check import check_backend, check_output_file

VIEWS = ("front", "side", "three_quarter", "right", "back", "top", "all")
# --view all: a 2 x 2 contact image, row-major
SHEET_VIEWS = (("front", "front"), ("side", "left side"), ("three_quarter", "three-quarter"),
               ("right", "right side"))


def find_model_file(model: Path) -> Path:
    """The .wrl of a model file or directory (rules: :func:`pipeline.model_dir.model_wrl`)."""
    from pipeline.model_dir import model_wrl

    if model.suffix.lower() == ".glb" and model.is_file():     # an export reads back
        return model
    return model_wrl(model)


def load_model(model: Path):
    """(Scene, path of its .wrl) for a model file or directory; InputError on bad input."""
    from headmodel.formats import vrml97

    path = find_model_file(model)
    if path.suffix.lower() == ".glb":
        from pipeline.commands_export import read_glb_scene

        return read_glb_scene(path), path
    return vrml97.read(path), path


def model_picture(scene, view: str, size: int, backend: str, base_dir=None, title=None):
    """(H, W, 3) uint8 picture of ``scene``: one preset view, or 'all' as a labelled 2 x 2 sheet."""
    from headmodel import render

    try:
        if view != "all":
            return render.render_scene(scene, view, (size, size), backend=backend, base_dir=base_dir)
        tiles = [render.render_scene(scene, v, (size, size), backend=backend, base_dir=base_dir)
                 for v, _ in SHEET_VIEWS]
    except (ValueError, RuntimeError) as e:
        raise InputError(f"cannot draw the model: {e}") from None
    sheet = render.contact_sheet(tiles, [label for _, label in SHEET_VIEWS], cols=2)
    return render.add_title(sheet, title) if title else sheet


@app.command()
def show(
    model: Path = typer.Argument(..., help="a .wrl file, a model directory or an exported .glb"),
    output: Path = typer.Option(..., "-o", "--output", help="the picture to write (.png)"),
    view: str = typer.Option("front", "--view", help=f"one of: {', '.join(VIEWS)}"),
    size: int = typer.Option(512, "--size", help="pixels per side of one view"),
    backend: str = typer.Option("auto", "--backend", help="auto | numpy | open3d"),
) -> None:
    """A picture of a model (``--view all``: front, side, three-quarter and other side)."""
    from headmodel import render

    if view not in VIEWS:
        raise InputError(f"--view must be one of {', '.join(VIEWS)}, got {view!r}")
    check_backend(backend)
    if not 16 <= size <= 4096:
        raise InputError(f"--size must be between 16 and 4096 pixels, got {size}")
    path = find_model_file(model)
    check_output_file(output, (".png",))
    scene, path = load_model(path)
    image = model_picture(scene, view, size, backend, base_dir=path.parent,
                          title=path.name.removesuffix(".wrl") if view == "all" else None)
    render.save_png(output, image)
    typer.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]})")
