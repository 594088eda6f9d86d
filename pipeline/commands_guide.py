"""``headforge grid-guide -o guide.pdf``: the painted grid on the generic head, life size.

The photo path labels the lines painted on a person's head by the generic head's own grid
(:func:`headmodel.grid.generic_grid`: every second edge loop from the nose tip).  The guide is
for the person who paints it: the generic head drawn front, side (the face's left, the side
photo's view) and three-quarter on A3 pages at 1:1 (10 mm and 50 mm bars to check the
print), the grid lines as vectors where the head does not hide them, and a page on how to
paint and photograph.  Life size holds in the plane through the head's centre: the views
are drawn from 10 m away, so the nose and the ears differ from it by about 1 %.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from headmodel.errors import InputError
from pipeline.cli import app

__all__ = ["GUIDE_VIEWS", "PAGE_MM", "view_drawing", "write_guide", "grid_guide"]

#: (preset name, page title) of the drawn views
GUIDE_VIEWS = (("front", "front"), ("side", "left side (the side photo's view)"),
               ("three_quarter", "three-quarter, from the face's left"))
#: A3 portrait (width, height) mm: a life-size head with its neck fits it with margins
PAGE_MM = (297.0, 420.0)
_DISTANCE_MM = 10000.0          # far enough that the perspective scale varies ~1 % over a head
_PX_PER_MM = 3.0
_PAINT_RGB = (0.10, 0.16, 0.55)
_LINE_MM = 1.5                  # the width to paint (issue: 1.3-1.8 mm lines)
_DEPTH_TOL_MM = 1.5             # a line point this close behind the nearest surface is seen

_HOW_TO = """\
How to paint the grid

1. Print this guide at 100 % (actual size, no "fit to page"); the bars on each page must
   measure 10 mm and 50 mm.  The views show the generic head: a real head differs in size
   and shape, so copy the pattern (which line meets which, how many cells between the nose
   and the ear), not the distances.
2. Paint in dark blue (face paint or a blue eyeliner pencil): the fit looks for blue on
   skin, any skin tone.  Lines about 1.5 mm wide (1.3-1.8 mm), unbroken, crossing
   cleanly; a little wobble does not matter, a gap or a smeared crossing does.
3. Start at the nose tip (the red ring): the vertical line down the middle of the face and
   the line across the nose tip, then every line parallel to them, keeping the number of
   cells of the guide.  Paint around the eyes and the lips as drawn, not on the eyelids'
   inner rims or inside the lips.  Hair hides the scalp's lines: paint only skin you can see.

How to photograph

4. One front photo and one photo of the face's left side (camera 90 degrees to the left of
   the nose line), the person still between the two, with the ChArUco board named in
   subject.toml held flat and fully visible in both photos, below the chin, in front of
   the chest.
5. Camera 1-1.5 m from the face, the head filling about a third of the frame's height;
   even, soft light without flash glare; a plain wall behind the head; hair off the
   forehead and ears; nothing covering the neck.
6. Save the best quality the camera offers (PNG, or JPEG at quality 90 or more).  The fit
   reports the photo and the reason when the grid or the board cannot be read.
"""


def view_drawing(scene, grid: np.ndarray, view: str, *, marks: np.ndarray | None = None,
                 px_per_mm: float = _PX_PER_MM, base_dir=None):
    """A life-size drawing of ``scene`` (generic head, model mm) seen from preset ``view``.

    grid  : (G, 2) int64 Face vertex pairs that carry paint
    marks : optional (M, 3) model points to place on the page too
    base_dir : the folder the scene's texture files are relative to
    returns image (H, W, 3) uint8 shaded head, extent (4,) mm (left, right, bottom, top) of
    the image on the page (centred on the head), segments (S, 2, 2) mm: the visible pieces
    of the grid lines, and marks (M, 2) mm on the page
    """
    from headmodel import render
    from headmodel.camera import PRESETS, Camera
    from headmodel.raster import rasterize

    pts = np.concatenate([(m[:3, :3] @ s.geometry.points.T + m[:3, 3:]).T for s, m in scene.shapes()])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2.0
    direction, up = PRESETS[view]
    half = float(np.linalg.norm(hi - lo)) / 2.0 * 1.02          # any view of the box fits
    size = int(np.ceil(2.0 * half * px_per_mm))
    fov = float(np.degrees(2.0 * np.arctan(size / (2.0 * px_per_mm) / _DISTANCE_MM)))
    cam = Camera.look_at(target + direction * _DISTANCE_MM, target, up, (size, size), fov,
                         near=_DISTANCE_MM - 4.0 * half, far=_DISTANCE_MM + 4.0 * half)
    image = render.render_scene(scene, cam, backend="numpy", base_dir=base_dir)
    # the depth buffer of the whole head decides which bits of line are seen
    Vs, Fs, base = [], [], 0
    for s, m in scene.shapes():
        F = s.geometry.triangles()
        if len(F):
            Vs.append(s.geometry.points @ m[:3, :3].T + m[:3, 3])
            Fs.append(F + base)
            base += len(Vs[-1])
    V, F = np.concatenate(Vs), np.concatenate(Fs)
    uv, depth = cam.project(V)
    tri, bary = rasterize(uv, 1.0 / depth, F, size, size)
    zbuf = np.full(size * size, np.inf)
    hit = tri >= 0
    zbuf[hit] = 1.0 / (bary[hit] * (1.0 / depth)[F[tri[hit]]]).sum(axis=1)
    W = scene.world_points("Face")

    def page(p3: np.ndarray) -> np.ndarray:
        puv, _ = cam.project(p3)
        return np.stack([puv[:, 0] - (size - 1) / 2.0, (size - 1) / 2.0 - puv[:, 1]], axis=1) / px_per_mm

    steps = np.linspace(0.0, 1.0, 9)
    P = W[grid[:, 0], None] * (1 - steps[None, :, None]) + W[grid[:, 1], None] * steps[None, :, None]
    puv, pd = cam.project(P.reshape(-1, 3))
    ix = np.clip(np.round(puv).astype(np.int64), 0, size - 1)
    seen = (pd <= zbuf[ix[:, 1] * size + ix[:, 0]] + _DEPTH_TOL_MM).reshape(len(grid), len(steps))
    mm = page(P.reshape(-1, 3)).reshape(len(grid), len(steps), 2)
    both = seen[:, :-1] & seen[:, 1:]
    segs = np.stack([mm[:, :-1][both], mm[:, 1:][both]], axis=1)
    r = size / (2.0 * px_per_mm)
    marks_mm = page(np.asarray(marks, np.float64).reshape(-1, 3)) if marks is not None else np.zeros((0, 2))
    return image, np.array([-r, r, -r, r]), segs, marks_mm


def _view_page(pdf, image, extent, segs, title: str, seed_mm) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    W, H = PAGE_MM
    fig = plt.figure(figsize=(W / 25.4, H / 25.4))
    # the axes span the page exactly: one data unit (mm) is one millimetre of paper
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(-W / 2.0, W / 2.0)
    ax.set_ylim(-H / 2.0, H / 2.0)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.imshow(image, extent=tuple(extent), interpolation="bilinear")
    lw_pt = _LINE_MM / 25.4 * 72.0
    ax.add_collection(LineCollection(segs, colors=[_PAINT_RGB], linewidths=lw_pt, capstyle="round"))
    if seed_mm is not None:
        ax.add_patch(plt.Circle(tuple(seed_mm), 4.0, fill=False, color="red", lw=1.0))
    x0, y0 = -W / 2.0 + 15.0, -H / 2.0 + 15.0
    for length, dy in ((10.0, 0.0), (50.0, 8.0)):
        ax.plot([x0, x0 + length], [y0 + dy, y0 + dy], color="black", lw=1.5, solid_capstyle="butt")
        ax.text(x0 + length + 3.0, y0 + dy, f"{length:.0f} mm", va="center", fontsize=8)
    ax.text(-W / 2.0 + 15.0, H / 2.0 - 15.0, f"HeadForge grid guide: {title}", fontsize=14, va="top")
    ax.text(-W / 2.0 + 15.0, H / 2.0 - 24.0, "life size (1:1) on A3; print at 100 %: the bars below must "
            "measure 10 mm and 50 mm.  Red ring: the nose tip, where the grid starts.", fontsize=8, va="top")
    pdf.savefig(fig)
    plt.close(fig)


def _text_page(pdf) -> None:
    import matplotlib.pyplot as plt

    W, H = PAGE_MM
    fig = plt.figure(figsize=(W / 25.4, H / 25.4))
    fig.text(15.0 / W, 1.0 - 15.0 / H, _HOW_TO, fontsize=12, va="top", family="monospace")
    pdf.savefig(fig)
    plt.close(fig)


def write_guide(path: Path) -> int:
    """Write the guide PDF to ``path`` atomically; returns its page count."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_pdf import PdfPages

    from headmodel.atomic import atomic_path
    from headmodel.feature_points import feature_point_positions
    from headmodel.generic import generic_dir, load_generic_head
    from headmodel.grid import generic_grid

    scene, fps = load_generic_head()
    grid = generic_grid(scene.node("Face"), fps)
    tip = feature_point_positions(scene, fps).get("9.3")
    pages = 0
    with atomic_path(path, suffix=".pdf") as tmp:
        with PdfPages(tmp, metadata={"Title": "HeadForge grid guide"}) as pdf:
            _text_page(pdf)
            pages += 1
            for view, title in GUIDE_VIEWS:
                marks = None if tip is None else np.asarray(tip)[None]
                image, extent, segs, seed = view_drawing(scene, grid, view, marks=marks, base_dir=generic_dir())
                _view_page(pdf, image, extent, segs, title, seed[0] if len(seed) else None)
                pages += 1
    return pages


@app.command("grid-guide")
def grid_guide(
    output: Path = typer.Option(..., "-o", "--output", help="the guide to write (.pdf)"),
) -> None:
    """A printable guide to painting the grid: the generic head's grid, life size (A3 PDF)."""
    from pipeline.output_check import check_output_file

    check_output_file(output, (".pdf",))
    try:
        pages = write_guide(output)
    except (ValueError, RuntimeError) as e:
        raise InputError(f"cannot draw the grid guide: {e}") from None
    typer.echo(f"wrote {output} ({pages} pages, A3, life size)")
