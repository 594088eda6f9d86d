"""ADT evaluation speed: compiled sparse evaluation against the per-table reference loop.

A dense ADT on a head-sized mesh: every one of the 66 low-level FAPs moves ~2,000 vertices
of the Face over 3 intervals (a spatially coherent patch, as a real table is).  Frames draw
every FAP uniformly over its usable range.  Single thread: scipy's sparse products are
single-threaded; BLAS/OpenMP pools are pinned to 1 before numpy loads when this module is
first to import it.  Targets: compiled.deform >= 2,000 frames/s and >= 20x the reference.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

GENERIC = Path(__file__).resolve().parents[1] / "data" / "generic_head" / "generic_head.wrl"
N_VERTICES, N_MOVED, N_FRAMES = 14_000, 2_000, 200


def _scene():
    """(scene, source): the generic head if built, else a synthetic 14k-vertex sphere Face."""
    from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform

    if GENERIC.exists():
        from headmodel.formats import vrml97
        scene = vrml97.read(GENERIC)
        if "Face" in scene.meshes():
            return scene, f"generic head ({GENERIC.name})"
    n = int(np.sqrt(N_VERTICES / 2))
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 2 * n, endpoint=False), np.linspace(0.1, np.pi - 0.1, n))
    pts = 90 * np.stack([np.sin(v) * np.sin(u), np.cos(v), np.sin(v) * np.cos(u)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(2 * n), indexing="ij")
    a, b = i * 2 * n + j, i * 2 * n + (j + 1) % (2 * n)
    quads = np.stack([a, a + 2 * n, b + 2 * n, b], -1).reshape(-1)
    face = IndexedFaceSet("Face", pts, np.full(len(quads) // 4, 4), quads)
    return Scene([Transform("Head", [Shape("FaceShape", face)])]), f"synthetic sphere ({len(pts)} vertices)"


def _dense_adt(scene, rng):
    from scipy.spatial import cKDTree

    from headmodel.adt import ADT, MeshTable, ParameterTable
    from headmodel.faps import fap_table

    pts = scene.meshes()["Face"].points
    tree = cKDTree(pts)
    tables, ranges = [], []
    for fap in fap_table()[2:]:
        lo = fap.range_min if fap.range_min is not None else (-1000 if fap.bidirectional else 0)
        hi = fap.range_max if fap.range_max is not None and fap.range_max > 0 else 1000
        borders = [lo, 0, hi // 2, hi] if lo < 0 else [0, hi // 3, 2 * hi // 3, hi]
        _, idx = tree.query(pts[rng.integers(len(pts))], k=min(N_MOVED, len(pts)))
        d = rng.normal(scale=0.01, size=(len(idx), 3, 3))
        tables.append(ParameterTable(fap.number, "", [MeshTable("Face", borders, np.sort(idx), d)]))
        ranges.append((lo, hi))
    fapu = {"ES0": 66.0, "IRISD0": 12.0, "ENS0": 33.0, "MNS0": 24.0, "MW0": 52.0}
    return ADT(fapu, tables), np.array(ranges, dtype=np.float64)


def _rate(fn, frames, min_s: float = 1.0) -> float:
    """Frames per second of fn(frame) over ``frames`` (repeated until ``min_s`` elapsed)."""
    done, t0 = 0, time.perf_counter()
    while True:
        for f in frames:
            fn(f)
        done += len(frames)
        dt = time.perf_counter() - t0
        if dt >= min_s:
            return done / dt


def main() -> None:
    from headmodel.adt_eval import FAPValues, compile_adt, evaluate_reference

    rng = np.random.default_rng(7)
    scene, source = _scene()
    adt, ranges = _dense_adt(scene, rng)
    t0 = time.perf_counter()
    compiled = compile_adt(adt, scene)
    t_compile = time.perf_counter() - t0
    low = np.zeros((N_FRAMES, 68))
    low[:, 2:] = rng.uniform(ranges[:, 0], ranges[:, 1], size=(N_FRAMES, 66))
    frames = [FAPValues(row) for row in low]

    ref = _rate(lambda f: evaluate_reference(adt, scene, f), frames[:20], 2.0)
    rows = [("evaluate_reference (baseline)", ref),
            ("compiled.apply (Scene copy)", _rate(lambda f: compiled.apply(scene, f), frames[:50])),
            ("compiled.deform", _rate(compiled.deform, frames, 2.0))]
    batch_t = time.perf_counter()
    for _ in range(3):
        compiled.evaluate_batch(low)
    rows.append((f"compiled.evaluate_batch ({N_FRAMES}/call)", 3 * N_FRAMES / (time.perf_counter() - batch_t)))

    raw = sum(m.displacements.nbytes + m.vertices.nbytes + m.borders.nbytes for t in adt.tables for m in t.meshes)
    nnz = sum(b.nnz for b in compiled.matrices.values())
    print(f"  mesh: {source}; {len(adt.tables)} FAP tables x ~{N_MOVED} vertices x 3 intervals; "
          f"{compiled.n_columns} columns, {nnz:,} nonzeros; compile {t_compile:.2f} s")
    print(f"  {'evaluation':38s} {'frames/s':>10s} {'x baseline':>11s}")
    for name, rate in rows:
        print(f"  {name:38s} {rate:10.0f} {rate / ref:10.1f}x")
    deform = rows[2][1]
    print(f"  targets: deform >= 2000 frames/s: {'met' if deform >= 2000 else 'NOT met'}; "
          f">= 20x baseline: {'met' if deform >= 20 * ref else 'NOT met'}")
    print(f"  memory: compiled matrices {compiled.nbytes / 1e6:.1f} MB vs raw tables {raw / 1e6:.1f} MB "
          f"({compiled.nbytes / raw:.2f}x)")


if __name__ == "__main__":
    main()
