"""Simulated scanner and point-to-surface speed on a ~30k-triangle head-sized ellipsoid.

Scanner: seconds for one scan of each kind at its default resolution (~200k points), points
and range-mesh output.  Distance: 200k near-surface points, headmodel.surface_distance
(open3d RaycastingScene + float64 refinement) against the baseline
igl.point_mesh_squared_distance, as a ratio (baseline / ours: > 1 means faster).
"""

from __future__ import annotations

import time

import numpy as np


def _head(resolution: int = 87):
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_sphere(1.0, resolution)
    V = np.asarray(m.vertices) * [80.0, 115.0, 95.0]
    F = np.asarray(m.triangles).astype(np.int64)
    labels = np.where(V[F].mean(axis=1)[:, 1] > 60.0, "hair", "skin")
    return V, F, labels


def _best(fn, repeats: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _generic_head():
    """(V, F, labels) of headmodel/data/generic_head when it is built, else None."""
    try:
        from headmodel.generic import load_generic_head
        from synth.truth import head_arrays

        return head_arrays(load_generic_head()[0])
    except (ImportError, OSError, ValueError):
        return None


def _scan_row(name, V, F, labels, settings) -> None:
    from synth.scanner import scan

    sec, res = _best(lambda: scan(V, F, settings, seed=0, labels=labels), 2)
    nf = 0 if res.faces is None else len(res.faces)
    print(f"  {name:<46}{len(res.points):>10}{nf:>10}{sec:>10.3f}")


def main() -> None:
    import igl

    from headmodel.surface_distance import point_to_surface
    from synth.scanner import ScannerSettings

    V, F, labels = _head()
    print(f"  head: {len(V)} vertices, {len(F)} triangles (ellipsoid 160 x 230 x 190 mm, hair cap)")
    print(f"  {'scanner':<46}{'points':>10}{'faces':>10}{'seconds':>10}")
    for kind in ("cylindrical", "structured_light"):
        for output in ("points", "mesh"):
            _scan_row(kind + " " + output, V, F, labels, ScannerSettings(kind=kind, output=output))
    generic = _generic_head()
    if generic is not None:
        for kind in ("cylindrical", "structured_light"):
            _scan_row(f"generic head ({len(generic[1])} triangles) {kind}", *generic, ScannerSettings(kind=kind))
    rng = np.random.default_rng(0)
    tri = rng.integers(0, len(F), 200_000)
    w = rng.dirichlet(np.ones(3), 200_000)
    P = np.einsum("ik,ikj->ij", w, V[F[tri]]) + rng.normal(scale=2.0, size=(200_000, 3))
    ours, (d, *_) = _best(lambda: point_to_surface(P, V, F))
    base, (sq, *_) = _best(lambda: igl.point_mesh_squared_distance(P, V, F))
    agree = float(np.abs(d - np.sqrt(sq)).max())
    print(f"  {'point_to_surface, 200k points':<40}{'seconds':>10}")
    print(f"  {'headmodel (open3d)':<40}{ours:>10.3f}")
    print(f"  {'igl.point_mesh_squared_distance':<40}{base:>10.3f}")
    print(f"  ratio igl / ours: {base / ours:.2f}   (max |difference| {agree:.1e} mm)")


if __name__ == "__main__":
    main()
