"""VRML 97 read/write speed on a ~100k-vertex quad mesh, against pymeshlab (MeshLab's importer).

Baselines in the same run: ``pymeshlab.MeshSet().load_new_mesh`` of the very file we wrote
(ratio = pymeshlab seconds / ours, so > 1 means we are faster), and MeshLab's own .wrl
export of the same mesh for writing.  Best of 3 each.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from headmodel.formats import vrml97
from headmodel.scenegraph import IndexedFaceSet, Scene, Shape, Transform


def quad_sphere(n: int = 317) -> IndexedFaceSet:
    """An n x n grid of quads wrapped on a 100 mm sphere: n*n points, (n-1)^2 quads, with uv."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    theta, phi = u.ravel() * 2 * np.pi, (v.ravel() - 0.5) * 0.95 * np.pi
    pts = 100.0 * np.stack([np.cos(phi) * np.sin(theta), np.sin(phi), np.cos(phi) * np.cos(theta)], 1)
    ij = np.arange(n * n).reshape(n, n)
    quads = np.stack([ij[:-1, :-1], ij[:-1, 1:], ij[1:, 1:], ij[1:, :-1]], -1).reshape(-1, 4)
    return IndexedFaceSet("Face", pts, np.full(len(quads), 4), quads.ravel(),
                          tex_points=np.stack([u.ravel(), v.ravel()], 1), crease_angle=1.2, solid=False)


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    import pymeshlab

    ifs = quad_sphere()
    scene = Scene([Transform("Head", [Shape("FaceShape", ifs)], translation=[0, 1600, 0])])
    with tempfile.TemporaryDirectory() as d:
        path, theirs = Path(d) / "head.wrl", Path(d) / "meshlab.wrl"
        t_write = best_of(lambda: vrml97.write(scene, path))
        t_read = best_of(lambda: vrml97.read(path))
        back = vrml97.read(path).node("Face")
        assert np.array_equal(back.points, ifs.points) and np.array_equal(back.face_index, ifs.face_index)

        def meshlab_load():
            ms = pymeshlab.MeshSet()
            ms.load_new_mesh(str(path))
            return ms

        t_ml_read = best_of(meshlab_load)
        ms = meshlab_load()
        assert ms.current_mesh().vertex_number() == ifs.n_points
        t_ml_write = best_of(lambda: ms.save_current_mesh(str(theirs)))
        size = path.stat().st_size / 1e6
    print(f"  mesh: {ifs.n_points} vertices, {ifs.n_faces} quads (+ uv), file {size:.1f} MB")
    print(f"  {'operation':<28}{'ours s':>9}{'pymeshlab s':>13}{'ratio':>8}")
    for name, ours, ml in (("read .wrl", t_read, t_ml_read), ("write .wrl", t_write, t_ml_write)):
        print(f"  {name:<28}{ours:>9.3f}{ml:>13.3f}{ml / ours:>7.2f}x")
    print("  ratio = pymeshlab time / ours (> 1: ours faster); pymeshlab writes triangles only")


if __name__ == "__main__":
    main()
