"""Heat-map colours and 2-D annotations on rendered images (matplotlib Agg, no display).

Re-exported by :mod:`headmodel.render`; every function takes and returns (H, W, 3) uint8.
"""

from __future__ import annotations

import numpy as np

__all__ = ["heat_colors", "annotate", "add_title", "add_colorbar", "contact_sheet"]

CMAPS = ("viridis", "magma", "coolwarm")
_NAN_COLOR = (0.5, 0.5, 0.5)


def heat_colors(values, vmin: float | None = None, vmax: float | None = None,
                cmap: str = "viridis") -> np.ndarray:
    """values (N,) -> (N, 3) float64 colours in [0, 1] for per-vertex heat maps.

    vmin, vmax : the values at the colour map's ends (default: the finite min / max);
                 values outside are clamped, NaN is mid grey
    cmap       : 'viridis' | 'magma' | 'coolwarm' (or any other matplotlib colour map)
    """
    cm = _cmap(cmap)
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    finite = np.isfinite(v)
    lo = float(vmin) if vmin is not None else (float(v[finite].min()) if finite.any() else 0.0)
    hi = float(vmax) if vmax is not None else (float(v[finite].max()) if finite.any() else 1.0)
    span = hi - lo if hi > lo else 1.0
    s = np.clip((np.where(finite, v, lo) - lo) / span, 0.0, 1.0)
    out = cm(s)[:, :3].astype(np.float64)
    out[~finite] = _NAN_COLOR
    return out


def annotate(image: np.ndarray, points_2d, labels, *, color: str = "#e0102a",
             fontsize: float = 7.0) -> np.ndarray:
    """Mark feature points and write their labels.

    image     : (H, W, 3) uint8
    points_2d : (K, 2) pixel coordinates (the convention of Camera.project)
    labels    : K strings (e.g. MPEG-4 feature point names '9.3')
    """
    img = _image(image)
    pts = np.asarray(points_2d, dtype=np.float64).reshape(-1, 2)
    labels = [str(s) for s in labels]
    if len(labels) != len(pts):
        raise ValueError(f"{len(pts)} points but {len(labels)} labels")
    h, w = img.shape[:2]
    fig, ax = _figure(w, h)
    _show(ax, img)
    ok = np.isfinite(pts).all(axis=1)
    ax.scatter(pts[ok, 0], pts[ok, 1], s=10, c=color, edgecolors="white", linewidths=0.5)
    for (x, y), text in zip(pts[ok], np.asarray(labels, dtype=object)[ok]):
        ax.annotate(text, (x, y), xytext=(3, 3), textcoords="offset points", fontsize=fontsize,
                    color=color)
    return _pixels(fig, w, h)


def add_title(image: np.ndarray, text: str, *, fontsize: float | None = None) -> np.ndarray:
    """image (H, W, 3) uint8 -> (H + band, W, 3) with ``text`` centred in a white band on top."""
    img = _image(image)
    h, w = img.shape[:2]
    band = max(20, h // 14)
    fig, _ = _figure(w, band, axes=False)
    fig.text(0.5, 0.5, text, ha="center", va="center", fontsize=fontsize or band * 0.42)
    return np.concatenate([_pixels(fig, w, band), img], axis=0)


def add_colorbar(image: np.ndarray, vmin: float, vmax: float, cmap: str = "viridis", *,
                 label: str = "") -> np.ndarray:
    """image (H, W, 3) uint8 -> (H, W + bar, 3) with a labelled vertical colour bar on the right."""
    from matplotlib.colorbar import ColorbarBase
    from matplotlib.colors import Normalize

    img = _image(image)
    h, w = img.shape[:2]
    bar = max(70, w // 5)
    fig, _ = _figure(bar, h, axes=False)
    ax = fig.add_axes((0.12, 0.08, 0.16, 0.84))
    cb = ColorbarBase(ax, cmap=_cmap(cmap), norm=Normalize(vmin=vmin, vmax=vmax))
    cb.ax.tick_params(labelsize=max(6, h // 60))
    if label:
        cb.set_label(label, fontsize=max(6, h // 55))
    return np.concatenate([img, _pixels(fig, bar, h)], axis=1)


# a tile's label sits this far into the tile, in a white box padded by this many points
LABEL_INSET_PX = 8.0
LABEL_PAD_PT = 2.0
_MIN_FONT = 5.0                         # below this a label on one line is hard to read


def contact_sheet(images, labels=None, cols: int = 2, *, fontsize: float | None = None,
                  fit_labels: bool = False) -> np.ndarray:
    """Tile same-size images (each (H, W, 3) uint8) row-major into a grid, label each tile.

    fit_labels : shrink the font (from ``fontsize``, default tile width / 24 within 5..9 pt)
                 or break a label before ' = ' so every label stays inside its tile
                 (:func:`fitted_labels`); otherwise ``fontsize`` (default tile height / 40).
    """
    imgs = [_image(i) for i in images]
    if not imgs:
        raise ValueError("no images to tile")
    h, w = imgs[0].shape[:2]
    if any(i.shape != imgs[0].shape for i in imgs):
        raise ValueError("contact_sheet needs images of one size")
    rows = -(-len(imgs) // cols)
    sheet = np.full((rows * h, cols * w, 3), 255, dtype=np.uint8)
    for k, im in enumerate(imgs):
        r, c = divmod(k, cols)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = im
    if not labels:
        return sheet
    if fit_labels:
        labels, fontsize = fitted_labels(labels, w, h, fontsize)
    fig, ax = _figure(cols * w, rows * h)
    _show(ax, sheet)
    for k, text in enumerate(labels):
        r, c = divmod(k, cols)
        ax.text(c * w + LABEL_INSET_PX, r * h + LABEL_INSET_PX, str(text), ha="left", va="top",
                fontsize=fontsize or h / 40,
                bbox=dict(facecolor="white", alpha=0.75, edgecolor="none", pad=LABEL_PAD_PT))
    return _pixels(fig, cols * w, rows * h)


def fitted_labels(labels, tile_w: int, tile_h: int, preferred: float | None = None) -> tuple[list[str], float]:
    """(labels, font size in pt) so every label lies inside a tile_w x tile_h tile: the
    preferred size (default tile width / 24, 5..9 pt) where the longest label fits on one
    line, else the larger of a smaller size on one line and the labels broken before ' = '
    onto two lines (which must leave two thirds of the tile's height to the picture)."""
    labels = [str(t) for t in labels]
    room = tile_w - LABEL_INSET_PX - 2 * LABEL_PAD_PT * 100 / 72 - 1.0    # points at 100 dpi
    size = preferred if preferred is not None else max(_MIN_FONT, min(9.0, tile_w / 24))
    one = float(min(size, room / max(_text_px(labels), 1e-9)))
    if one >= size:
        return labels, one
    two_lines = [t.replace(" = ", "\n= ", 1) for t in labels]
    two = float(min(size, room / max(_text_px(two_lines), 1e-9),
                    tile_h / 3 / max(_text_px(two_lines, "height"), 1e-9)))
    return (two_lines, two) if two > one else (labels, one)


def _text_px(labels: list[str], what: str = "width") -> float:
    """The largest width (or height) in pixels of the labels set at 1 pt (text scales linearly)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(dpi=100)
    renderer = FigureCanvasAgg(fig).get_renderer()
    # measured at 10 pt: at 1 pt the glyph hinting rounds too coarsely
    texts = [fig.text(0, 0, t, fontsize=10.0) for t in set(labels)]
    return max((getattr(t.get_window_extent(renderer), what) for t in texts), default=0.0) / 10.0


# -- matplotlib plumbing -------------------------------------------------------------------
def _cmap(name: str):
    import matplotlib

    try:
        return matplotlib.colormaps[name]
    except KeyError:
        raise ValueError(f"unknown colour map {name!r} (e.g. {', '.join(CMAPS)})") from None


def _image(image) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"image must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
    return img


def _figure(w: int, h: int, axes: bool = True):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w / 100.0, h / 100.0), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0)) if axes else None
    return fig, ax


def _show(ax, img: np.ndarray) -> None:
    h, w = img.shape[:2]
    ax.imshow(img, extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest")
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_axis_off()


def _pixels(fig, w: int, h: int) -> np.ndarray:
    """Rasterize the figure to exactly (h, w, 3) uint8."""
    fig.canvas.draw()
    buf = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
    out = np.full((h, w, 3), 255, dtype=np.uint8)
    hh, ww = min(h, buf.shape[0]), min(w, buf.shape[1])
    out[:hh, :ww] = buf[:hh, :ww]
    return out
