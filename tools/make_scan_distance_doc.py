"""docs/synth_scan_distance.png: a simulated scan coloured by its distance to the truth.

    .venv/bin/python tools/make_scan_distance_doc.py SUBJECT

The scan points are taken back to model coordinates by the true pose and coloured by their
distance to the true head surface: the depth noise (about 0.2 mm), the outliers, and the
holes in the hair, under the chin and in the ears show at a glance.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from headmodel.formats import read_mesh
    from headmodel.geometry import apply_matrix
    from headmodel.surface_distance import point_to_surface
    from synth.truth import head_arrays, read_truth

    subject = Path((argv or sys.argv[1:])[0])
    truth = read_truth(subject / "truth")
    P = apply_matrix(read_mesh(truth.scan_path).points, np.linalg.inv(truth.scan_pose))
    V, F, _ = head_arrays(truth.scene)
    d = point_to_surface(P, V, F)[0]
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.5), dpi=110)
    for ax, (i, j, title) in zip(axes, ((0, 1, "front (x, y)"), (2, 1, "side (z, y)"))):
        order = np.argsort(P[:, 2 if i == 0 else 0])          # far points first
        sc = ax.scatter(P[order, i], P[order, j], c=np.clip(d[order], 0, 1.0), s=0.3, cmap="magma_r",
                        vmin=0, vmax=1.0, rasterized=True)
        ax.set_aspect("equal")
        ax.set_title(title)
        ax.set_xlabel("mm")
    fig.colorbar(sc, ax=axes, shrink=0.8, label="distance to the true surface (mm, clipped at 1)")
    med, p95 = np.median(d), np.percentile(d, 95)
    fig.suptitle(f"{subject.name}: {len(P):,} scan points, distance to truth median {med:.3f} mm, "
                 f"p95 {p95:.3f} mm, outliers {np.mean(d > 2):.2%} beyond 2 mm")
    out = ROOT / "docs" / "synth_scan_distance.png"
    fig.savefig(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
