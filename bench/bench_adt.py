"""ADT evaluation speed: compiled sparse evaluation against the per-table reference loop.

A dense ADT on a head-sized mesh: every one of the 66 low-level FAPs moves ~2,000 vertices
of the Face over 3 intervals (a spatially coherent patch, as a real table is).  Frames draw
every FAP uniformly over its usable range.  Single thread: BLAS/OpenMP pools are pinned to 1
before numpy loads (this module sets them; ``bench/run.py`` imports it first of the numeric
ones).  Baseline and compiled paths are timed in alternating rounds and the medians reported,
so a burst of other work on this shared machine hits both.  Targets: compiled.deform >= 2,000
frames/s and >= 20x the reference.  A second table compares the row-block layout with plain
CSR on the shipped generic head ADT, a real, sparse one.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from headmodel.generic import generic_dir  # noqa: E402

GENERIC = generic_dir() / "generic_head.wrl"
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


def _rate(fn, frames, min_s: float = 0.3) -> float:
    """Frames per second of fn(frame) over ``frames`` (repeated until ``min_s`` elapsed)."""
    done, t0 = 0, time.perf_counter()
    while True:
        for f in frames:
            fn(f)
        done += len(frames)
        dt = time.perf_counter() - t0
        if dt >= min_s:
            return done / dt


def _rounds(candidates: dict, n_rounds: int = 5) -> tuple[dict[str, float], dict[str, float]]:
    """(rates, ratios): name -> median frames/s over interleaved rounds, and name -> median of
    each round's ratio to the first candidate (the baseline, timed next to it).
    candidates: name -> (fn, frames)."""
    rates: dict[str, list[float]] = {name: [] for name in candidates}
    for _ in range(n_rounds):
        for name, (fn, frames) in candidates.items():
            rates[name].append(_rate(fn, frames))
    base = np.array(next(iter(rates.values())))
    return ({name: float(np.median(r)) for name, r in rates.items()},
            {name: float(np.median(np.array(r) / base)) for name, r in rates.items()})


def _batch_rate(compiled, low) -> float:
    t0 = time.perf_counter()
    for _ in range(3):
        compiled.evaluate_batch(low)
    return 3 * len(low) / (time.perf_counter() - t0)


def _dense_table(scene, source, rng) -> None:
    from headmodel.adt_eval import FAPValues, compile_adt, evaluate_reference

    adt, ranges = _dense_adt(scene, rng)
    t0 = time.perf_counter()
    compiled = compile_adt(adt, scene)
    exact = compile_adt(adt, scene, dtype=np.float64)
    t_compile = time.perf_counter() - t0
    low = np.zeros((N_FRAMES, 68))
    low[:, 2:] = rng.uniform(ranges[:, 0], ranges[:, 1], size=(N_FRAMES, 66))
    frames = [FAPValues(row) for row in low[:40]]        # the same frames for every candidate
    rates, ratios = _rounds({"evaluate_reference (baseline)": (lambda f: evaluate_reference(adt, scene, f), frames),
                             "compiled.deform": (compiled.deform, frames),
                             "compiled.deform, float64 blocks": (exact.deform, frames),
                             "compiled.apply (Scene copy)": (lambda f: compiled.apply(scene, f), frames)})
    ref = rates["evaluate_reference (baseline)"]
    batch = f"compiled.evaluate_batch ({N_FRAMES}/call)"
    rates[batch] = _batch_rate(compiled, low)
    ratios[batch] = rates[batch] / ref
    raw = sum(m.displacements.nbytes + m.vertices.nbytes + m.borders.nbytes for t in adt.tables for m in t.meshes)
    face = compiled.matrices["Face"]
    print(f"  mesh: {source}; {len(adt.tables)} FAP tables x ~{N_MOVED} vertices x 3 intervals; "
          f"{compiled.n_columns} columns, {face.nnz:,} nonzeros in {len(face._blocks)} dense blocks "
          f"(+{face.residual.nnz} in CSR); compile {t_compile:.2f} s for both")
    print(f"  {'evaluation (medians of 5 interleaved rounds)':44s} {'frames/s':>9s} {'x baseline':>11s}")
    for name, rate in rates.items():
        print(f"  {name:44s} {rate:9.0f} {ratios[name]:10.1f}x")
    deform, ratio = rates["compiled.deform"], ratios["compiled.deform"]
    print(f"  targets: deform >= 2000 frames/s: {'met' if deform >= 2000 else 'NOT met'}; "
          f">= 20x baseline: {'met' if ratio >= 20 else 'NOT met'}")
    print(f"  memory: compiled {compiled.nbytes / 1e6:.1f} MB (float32 blocks; float64 {exact.nbytes / 1e6:.1f} MB)"
          f" vs raw tables {raw / 1e6:.1f} MB ({compiled.nbytes / raw:.2f}x)")


def _generic_table(scene, rng) -> None:
    """The shipped generic ADT: row blocks (auto) against all-CSR, both float32, one frame."""
    from headmodel import adt as adt_format
    from headmodel._row_blocks import RowBlocks
    from headmodel.adt_eval import FAPValues, compile_adt

    path = GENERIC.with_suffix(".adt")
    if not path.exists():
        return
    compiled = compile_adt(adt_format.read(path), scene)
    csr = {n: RowBlocks(b.tocsr(), compiled.neutral_points[n], layout="sparse") for n, b in compiled.matrices.items()}
    low = np.zeros((N_FRAMES, 68))
    low[:, 2:] = rng.uniform(-400, 400, size=(N_FRAMES, 66))
    weights = [compiled.weights(FAPValues(row)) for row in low]

    def run(mats):
        return lambda w: {n: m.matvec(w) for n, m in mats.items()}
    rates, ratios = _rounds({"plain CSR (baseline)": (run(csr), weights),
                             "row blocks, auto": (run(compiled.matrices), weights)})
    nbytes = {"plain CSR (baseline)": sum(m.nbytes for m in csr.values()), "row blocks, auto": compiled.nbytes}
    print(f"  generic head ADT ({path.name}, {len(compiled.tables)} tables, "
          f"{sum(m.nnz for m in csr.values()):,} nonzeros over {len(csr)} meshes), products only:")
    for name, rate in rates.items():
        print(f"  {name:44s} {rate:9.0f} {ratios[name]:10.2f}x   {nbytes[name] / 1e6:.2f} MB")


def main() -> None:
    rng = np.random.default_rng(7)
    scene, source = _scene()
    _dense_table(scene, source, rng)
    _generic_table(scene, rng)


if __name__ == "__main__":
    main()
