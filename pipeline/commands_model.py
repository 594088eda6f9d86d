"""Commands on a single model: ``show``, ``demo``."""

from __future__ import annotations

from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app

VIEWS = ("front", "side", "three_quarter", "right", "back", "top", "all")
# --view all: a 2 x 2 contact image, row-major
SHEET_VIEWS = (("front", "front"), ("side", "left side"), ("three_quarter", "three-quarter"),
               ("right", "right side"))


def find_model_file(model: Path) -> Path:
    """The .wrl of a model: ``model`` itself, or in a model directory ``<dir>/<name>.wrl``
    (name = the directory's name), else its single ``.wrl`` (``*.fdt.wrl`` excluded)."""
    model = Path(model)
    if not model.exists():
        raise InputError("no such file or directory", path=model)
    if model.is_file():
        if not model.name.lower().endswith((".wrl", ".wrl.gz", ".wrz")):
            raise InputError("not a model: expected a .wrl file or a model directory", path=model)
        return model
    own = model / f"{model.resolve().name}.wrl"
    if own.is_file():
        return own
    found = sorted(p for p in model.glob("*.wrl") if not p.name.endswith(".fdt.wrl"))
    if len(found) == 1:
        return found[0]
    if not found:
        raise InputError("not a model directory: it holds no .wrl file", path=model)
    raise InputError(f"several .wrl files and none named {own.name}: "
                     f"{', '.join(p.name for p in found)}", path=model)


def load_model(model: Path):
    """(Scene, path of its .wrl) for a model file or directory; InputError on bad input."""
    from headmodel.formats import vrml97

    path = find_model_file(model)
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
    model: Path = typer.Argument(..., help="a .wrl file or a model directory"),
    output: Path = typer.Option(..., "-o", "--output", help="the picture to write (.png)"),
    view: str = typer.Option("front", "--view", help=f"one of: {', '.join(VIEWS)}"),
    size: int = typer.Option(512, "--size", help="pixels per side of one view"),
    backend: str = typer.Option("auto", "--backend", help="auto | numpy | open3d"),
) -> None:
    """A picture of a model (``--view all``: front, side, three-quarter and other side)."""
    from headmodel import render

    if view not in VIEWS:
        raise InputError(f"--view must be one of {', '.join(VIEWS)}, got {view!r}")
    if backend not in render.BACKENDS:
        raise InputError(f"--backend must be one of {', '.join(render.BACKENDS)}, got {backend!r}")
    if not 16 <= size <= 4096:
        raise InputError(f"--size must be between 16 and 4096 pixels, got {size}")
    if output.suffix.lower() != ".png":
        raise InputError("the output must be a .png file", path=output)
    scene, path = load_model(model)
    image = model_picture(scene, view, size, backend, base_dir=path.parent,
                          title=path.name.removesuffix(".wrl") if view == "all" else None)
    render.save_png(output, image)
    typer.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]})")
