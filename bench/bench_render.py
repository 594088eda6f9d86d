"""Seconds per 512 x 512 frame, numpy z-buffer versus open3d/EGL, with the ratio numpy/open3d.

Meshes: a 20,480-triangle icosphere and, when it has been built, the generic head
(headmodel/data/generic_head/generic_head.wrl).  Each frame includes building the mesh and its
normals, as a preview or video frame of a deformed head does.
"""

from __future__ import annotations

import statistics
import time
import warnings
from pathlib import Path

import numpy as np

from headmodel.generic import generic_dir

SIZE = (512, 512)
GENERIC_HEAD = generic_dir() / "generic_head.wrl"


def _seconds_per_frame(draw, repeats: int) -> float:
    draw()                                   # warm-up: window / context creation, caches
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        draw()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _cases():
    import trimesh

    from headmodel import render

    s = trimesh.creation.icosphere(subdivisions=5, radius=100.0)
    V, F = np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64)
    cam = render.camera_preset("three_quarter", V.min(axis=0), V.max(axis=0), SIZE)
    yield "icosphere", len(F), lambda be: render.render_arrays(V, F, cam, backend=be)
    if GENERIC_HEAD.exists():
        from headmodel.formats import vrml97

        scene = vrml97.read(GENERIC_HEAD)
        n_tri = sum(len(m.triangles()) for m in scene.meshes().values())
        cam = render.scene_camera(scene, "three_quarter", SIZE)
        yield "generic_head", n_tri, lambda be: render.render_scene(
            scene, cam, backend=be, base_dir=GENERIC_HEAD.parent)


def main() -> None:
    from headmodel import _render_o3d

    have_o3d = _render_o3d.available()          # "auto" is numpy now: ask open3d itself
    if not have_o3d:
        print(f"  open3d unavailable: {_render_o3d.probe_error()}")
    if not GENERIC_HEAD.exists():
        print(f"  ({GENERIC_HEAD} not built yet: sphere only)")
    print(f"  {'mesh':<14}{'triangles':>10}{'numpy s/frame':>15}{'open3d s/frame':>16}"
          f"{'numpy/open3d':>14}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, n_tri, draw in _cases():
            t_np = _seconds_per_frame(lambda: draw("numpy"), 5)
            t_o3 = _seconds_per_frame(lambda: draw("open3d"), 10) if have_o3d else float("nan")
            print(f"  {name:<14}{n_tri:>10}{t_np:>15.4f}{t_o3:>16.4f}{t_np / t_o3:>13.1f}x")


if __name__ == "__main__":
    main()
