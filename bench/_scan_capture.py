"""How the scan conventions study scans a subject and writes the file (issue 16).

Two captures: a point cloud from orthographic range views (bench/_synthetic_scan.range_scan, a
yaw set per scan) and a triangle mesh from synth.scanner (the triangulated range grid of a
Cyberware-like turn or of one structured-light view in front).  The result is then put in a
random convention (one of the 24 axis frames turned by up to 20 degrees more, a unit, a shift)
and, for meshes, written to PLY or OBJ and read back with fitting.scan.cleaning.load_scan, so the
file path is the user's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["POINT_VIEWS", "PARTIAL_VIEWS", "MESH_VIEWS", "UNITS", "Capture", "point_capture", "mesh_capture",
           "random_frame", "with_extras"]

UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
# yaw sets (deg) of the orthographic views: around the face, ear to ear, front only, and the back too
POINT_VIEWS = ((-70, 0, 70), (-90, -30, 30, 90), (0,), (-60, 0, 60, 180))
# partial scans as a hand-held or phone capture leaves them: the front at a narrow yaw spread,
# or one side of the face (the other cheek and ear unseen)
PARTIAL_VIEWS = ((-30, 30), (-45, 0, 45), (-60, 60), (15, 60))
MESH_VIEWS = ("cylindrical 360", "structured light front")


@dataclass
class Capture:
    """A scan ready for the fit: scan (ScanCloud, in the file's convention), model_to_file (4, 4)
    from the subject's frame (mm) to the file's coordinates, and what describes it."""

    scan: object
    model_to_file: np.ndarray
    info: dict


def random_frame(rng):
    from scipy.spatial.transform import Rotation

    from fitting.scan.orientation import axis_frames

    R = axis_frames()[rng.integers(24)]
    tilt = Rotation.from_rotvec(rng.normal(size=3) / np.sqrt(3) * np.radians(rng.uniform(0, 20))).as_matrix()
    return R @ tilt


def _convention(rng):
    """(4, 4) subject mm -> file units, and the unit's name."""
    R = random_frame(rng)
    unit = list(UNITS)[rng.integers(len(UNITS))]
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R / UNITS[unit], rng.uniform(-300, 300, 3) / UNITS[unit]
    return M, unit


def with_extras(P, N, rng):
    """A floor or turntable disc under the neck (r 300 mm, 30 mm below) and 40 floaters up
    to 400 mm from the head, added to a scan P, N (model mm)."""
    lo = P.min(axis=0)
    c = P.mean(axis=0)
    m = 6000
    r, a = 300.0 * np.sqrt(rng.random(m)), rng.uniform(0, 2 * np.pi, m)
    floor = np.c_[c[0] + r * np.cos(a), np.full(m, lo[1] - 30.0), c[2] + r * np.sin(a)]
    floaters = c + rng.uniform(-400, 400, (40, 3))
    Nf = np.r_[np.tile([0.0, 1.0, 0.0], (m, 1)), rng.normal(size=(40, 3))]
    Nf /= np.linalg.norm(Nf, axis=1, keepdims=True)
    return np.vstack([P, floor, floaters]), np.vstack([N, Nf])


def point_capture(V, F, views, rng, *, extras: bool, normals: bool, crop=None) -> Capture:
    """A 60k-point cloud of V, F from orthographic views at yaws ``views`` (deg); crop: (angle
    deg, offset mm) keeps the points on one side of a line across the face (in the view
    plane, at that angle from +x, that far beyond the points' median): a scan missing its
    forehead, chin or one side."""
    from _synthetic_scan import range_scan

    from fitting.scan.cleaning import ScanCloud

    P, N, _, _ = range_scan(V, F, n_points=60000, yaw_spread_deg=views, seed=int(rng.integers(1 << 30)))
    info = {}
    if crop is not None:
        a = np.radians(crop[0])
        keep = (P - np.median(P, axis=0)) @ [np.cos(a), np.sin(a), 0.0] < crop[1]
        P, N = P[keep], N[keep]
        info = {"crop_deg": round(float(crop[0])), "crop_mm": round(float(crop[1]))}
    if extras:
        P, N = with_extras(P, N, rng)
    M, unit = _convention(rng)
    Pf = P @ M[:3, :3].T + M[:3, 3]
    Nf = N @ M[:3, :3].T if normals else None
    if Nf is not None:
        Nf /= np.linalg.norm(Nf, axis=1, keepdims=True)
    return Capture(ScanCloud(Pf, Nf, None, None, None, 1.0, "auto"), M,
                   {"views_deg": list(views), "output": "points", "true_unit": unit, "normals": normals,
                    "extras": "floor + floaters" if extras else "none", **info})


def mesh_capture(V, F, view, rng, folder, *, suffix: str, normals: bool) -> Capture:
    """A range mesh of V, F by synth.scanner (view: one of MESH_VIEWS), written as ``suffix``
    (.ply / .obj) in folder and read back."""
    from fitting.scan.cleaning import load_scan
    from headmodel.formats import obj, ply
    from headmodel.formats.meshdata import MeshData
    from synth.scanner import ScannerSettings, scan

    kind = "cylindrical" if view.startswith("cylindrical") else "structured_light"
    # the scanner's own pose and unit stay off: the study draws the convention itself
    s = ScannerSettings(kind=kind, output="mesh", unit="mm", max_pose_deg=0.0, max_shift_mm=0.0,
                        colors=False, normals="estimate" if normals else "none", image_size=(720, 720),
                        angular_step_deg=0.6, vertical_step_mm=0.8)
    res = scan(V, F, s, seed=int(rng.integers(1 << 30)))
    M, unit = _convention(rng)
    P = res.points @ M[:3, :3].T + M[:3, 3]
    Nf = None if res.normals is None else res.normals @ M[:3, :3].T
    if Nf is not None:
        Nf /= np.maximum(np.linalg.norm(Nf, axis=1, keepdims=True), 1e-12)
    path = folder / f"scan{suffix}"
    mesh = MeshData(P, faces=res.faces, normals=Nf)
    if suffix == ".obj":
        obj.write(path, mesh)
    else:
        ply.write(path, mesh)
    scan_cloud = load_scan(path, "auto")
    return Capture(scan_cloud, M @ res.pose,
                   {"views_deg": [view], "output": f"{suffix[1:].upper()} mesh", "true_unit": unit,
                    "normals": scan_cloud.normals is not None, "extras": "none",
                    "mesh_points": int(len(res.points)), "mesh_triangles": int(len(res.faces))})
