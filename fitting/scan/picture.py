"""Pictures of what the project sees in a scan: the frame found, the head cut, the features.

``scan_picture`` draws three panels with matplotlib (point splats, no renderer needed):
the scan as the file has it (seen along the found facing, the found up drawn as an arrow),
and the upright scan from the front and the side, with the generic head's coarse fit on
it (grey), the points the head cut dropped (blue) and the profile features (red).  Used by
``headforge inspect`` (inspect.png) and by a refused fit (fit_failed.png).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["scan_picture"]


def _thin(P: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    if len(P) <= n:
        return np.arange(len(P))
    return np.sort(np.random.default_rng(seed).choice(len(P), n, replace=False))


def scan_picture(path, raw_points: np.ndarray, upright: np.ndarray, kept: np.ndarray, rotation: np.ndarray,
                 *, generic: np.ndarray | None = None, features: dict | None = None,
                 title: str = "", lines: tuple[str, ...] = ()) -> None:
    """Write a PNG to ``path`` (atomically: temp name + rename).

    raw_points (N, 3) as loaded; upright (N, 3) mm in the found frame; kept (N,) bool the
    head cut; rotation (3, 3) model -> scan; generic (G, 3) the coarse-fitted generic head in
    the upright frame; features: name -> (3,) upright; lines: text printed under the title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    idx = _thin(raw_points, 30000)
    fig, axes = plt.subplots(1, 3, figsize=(15, 6.2))
    # the file's own frame, seen from the found facing: screen x = the face's right-to-left
    P = raw_points[idx] - raw_points[idx].mean(axis=0)
    R = np.asarray(rotation)
    ax = axes[0]
    ax.scatter(P @ R[:, 0], P @ R[:, 1], s=0.3, c=np.where(kept[idx], "0.25", "tab:blue"))
    ext = float(np.ptp(P @ R[:, 1])) or 1.0
    ax.annotate("", xy=(0, 0.45 * ext), xytext=(0, 0), arrowprops={"color": "tab:red", "width": 2})
    ax.set_title("as scanned, seen along the found facing\n(red: the found up; blue: cut away)")
    views = (("front (x, y)", 0, 1), ("side (z, y)", 2, 1))
    Q = upright[idx]
    for ax, (name, i, j) in zip(axes[1:], views):
        ax.scatter(Q[kept[idx], i], Q[kept[idx], j], s=0.3, c="0.25")
        ax.scatter(Q[~kept[idx], i], Q[~kept[idx], j], s=0.3, c="tab:blue")
        if generic is not None:
            ax.scatter(generic[:, i], generic[:, j], s=1.0, c="tab:orange", alpha=0.35)
        for k, p in (features or {}).items():
            ax.plot(p[i], p[j], "o", color="tab:red", ms=4)
            ax.annotate(k, (p[i], p[j]), fontsize=7, color="tab:red", xytext=(3, 3), textcoords="offset points")
        ax.set_title(f"upright, {name} mm\n(orange: generic head's coarse fit)")
    for ax in axes:
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    fig.suptitle(title + ("\n" + "\n".join(lines) if lines else ""), fontsize=10)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=90)
    plt.close(fig)
    tmp.replace(path)
