"""Fitting bench: our optimal-step NRICP against trimesh's nricp_amberg on the same inputs.

Template: the generic head's Face (package data), midpoint-subdivided once to ~17k vertices.
Target: the template smoothly deformed (anisotropic scale plus low-frequency bumps), seen by
three simulated range cameras as a 200k-point cloud with 0.2 mm depth noise and a hole over
one cheek.  Errors are fit-to-truth surface distances on the face (front of the head).
Baseline: ``trimesh.registration.nricp_amberg`` with its default steps, on the same template
and the same 200k points.  Then the whole neutral fit (fit_neutral_to_scan) on the 200k scan.

Environment: BENCH_FIT_SUBDIVIDE=0 benches the 4k-vertex Face itself (faster baseline).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def _template(subdivide: int):
    """(scene, feature points, V (n, 3), F (m, 3), source name): the Face midpoint-subdivided
    ``subdivide`` times for the NRICP timing; scene and feature points for the whole fit."""
    import open3d as o3d

    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    name = "generic head"
    V, F = scene.world_points("Face"), scene.node("Face").triangles()
    if subdivide:
        m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(V), o3d.utility.Vector3iVector(F))
        m = m.subdivide_midpoint(subdivide)
        V, F = np.asarray(m.vertices), np.asarray(m.triangles, dtype=np.int64)
    return scene, fps, V, F, f"{name} Face, subdivided x{subdivide}"


def _face_errors(Y, T, F, face):
    from headmodel.surface_distance import point_to_surface

    a = point_to_surface(Y[face], T, F)[0]
    b = point_to_surface(T[face], Y, F)[0]
    return np.median(a), np.percentile(a, 95), np.median(b), np.percentile(b, 95)


def main() -> None:
    from _synthetic_scan import range_scan, smooth_deformation

    from fitting.nonrigid.nricp import nricp
    from fitting.scan.cleaning import ScanCloud, clean_scan, working_cloud

    sub = int(os.environ.get("BENCH_FIT_SUBDIVIDE", "1"))
    scene, fps, V, F, name = _template(sub)
    T = smooth_deformation(V, seed=2, amplitude_mm=3.0)
    cheek = T[np.argmin(np.linalg.norm(T - (T.mean(axis=0) + [45, 0, 60]), axis=1))]
    P, N, _, _ = range_scan(T, F, n_points=200_000, noise_mm=0.2, holes=[(cheek, 15.0)])
    tip_z = V[:, 2].max()
    face = V[:, 2] > tip_z - 75.0
    print(f"  template: {name}, {len(V)} vertices, {len(F)} triangles; target {len(P)} points")

    t0 = time.perf_counter()
    work = working_cloud(clean_scan(ScanCloud(P, None), outliers_and_normals=False), 1.5)
    t_prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours = nricp(V, F, work.points, work.normals, work.boundary)
    t_ours = time.perf_counter() - t0 + t_prep
    e_ours = _face_errors(ours.points, T, F, face)

    import trimesh

    t0 = time.perf_counter()
    src = trimesh.Trimesh(V, F, process=False)
    # trimesh 5.2.4 needs use_faces=False for a point-cloud target (else AttributeError)
    Y_tm = np.asarray(trimesh.registration.nricp_amberg(src, trimesh.PointCloud(P), use_faces=False))
    t_tm = time.perf_counter() - t0
    e_tm = _face_errors(Y_tm, T, F, face)

    print(f"  {'method':34s} {'time s':>7s} {'fit>truth med/p95 mm':>22s} {'truth>fit med/p95 mm':>22s}")
    print(f"  {'ours (nricp, incl. scan prep)':34s} {t_ours:7.2f} {e_ours[0]:10.3f} /{e_ours[1]:7.3f}    "
          f"{e_ours[2]:10.3f} /{e_ours[3]:7.3f}")
    print(f"  {'trimesh nricp_amberg (default)':34s} {t_tm:7.2f} {e_tm[0]:10.3f} /{e_tm[1]:7.3f}    "
          f"{e_tm[2]:10.3f} /{e_tm[3]:7.3f}")
    print(f"  speed ratio trimesh/ours: {t_tm / t_ours:.1f}x  (target >= 5x); "
          f"our nodes {ours.info['nodes']}, solves {ours.info['solves']}")

    if scene is not None:
        from fitting.scan.fit_scan import fit_neutral_to_scan

        P2, _, _, C2 = range_scan(smooth_deformation(scene.world_points("Face"), seed=2),
                                  scene.node("Face").triangles(), n_points=200_000, noise_mm=0.2,
                                  pose_deg=(5.0, 12.0, 3.0), holes=[(cheek, 15.0)], with_colors=True)
        t0 = time.perf_counter()
        res = fit_neutral_to_scan(scene, fps, ScanCloud(P2, None, C2))
        dt = time.perf_counter() - t0
        m = res.metrics
        print(f"  whole neutral fit on a 200k-point scan (pose 5/12/3 deg): {dt:.2f} s  "
              f"stages {m['stage_seconds']}")
        s = m["scan_to_fit_mm"]
        print(f"  scan-to-fit median {s['median']:.3f} mean {s['mean']:.3f} p95 {s['p95']:.3f} mm")


if __name__ == "__main__":
    main()
