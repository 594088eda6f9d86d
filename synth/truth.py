"""A synthetic subject's ground truth on disk (``SUBJECT/truth/``): write, read, scan arrays.

The layout is documented in ``TRUTH.md`` beside this file; :func:`write_truth` is the one
writer (the subject generator calls it) and :func:`read_truth` the one reader
(``headforge evaluate``), so the two cannot drift apart.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.atomic import atomic_path, atomic_write_text
from headmodel.feature_points import feature_point_positions, read_feature_points, write_feature_points
from headmodel.formats import vrml97

__all__ = ["Truth", "write_truth", "read_truth", "head_arrays", "FACE", "NODE_LABELS", "REGION_LABELS"]

FACE = "Face"
# DEF-name fragment (lower case) -> scanner triangle label; the first match wins
NODE_LABELS = (("lid", "skin"), ("hair", "hair"), ("brow", "hair"), ("lash", "hair"), ("teeth", "teeth"),
               ("tooth", "teeth"), ("tongue", "tongue"), ("eye", "eye"), ("mouth", "mouth"))
# Face vertex region -> scanner triangle label
REGION_LABELS = (("ears", "ear"), ("ear", "ear"), ("interior", "mouth"), ("mouth_interior", "mouth"))


@dataclass
class Truth:
    """A subject's ground truth.

    root       : the truth folder
    scene      : the true neutral head (Scene; mm, MPEG-4 axes)
    positions  : {feature point label: (3,) float64 mm}, {} when not given
    points     : {label: FeaturePoint} on the generic topology, {} when not given
    face_mask  : (V_face,) bool over the true Face's vertices, or None
    scan_pose  : (4, 4) float64 model mm -> scan coordinates in the scan's unit, or None
    scan_path  : the scan file scan_pose.json names (absolute), or None
    scan_outlier : (N,) bool per scan point, or None (from scan_truth.npz)
    """

    root: Path
    scene: object
    positions: dict
    points: dict
    face_mask: np.ndarray | None
    scan_pose: np.ndarray | None
    scan_path: Path | None
    scan_outlier: np.ndarray | None = None


def head_arrays(scene, face_regions="generic") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every Shape in world coordinates, for the scanner: V (M, 3), F (T, 3) int64 and per-
    triangle labels (T,) str.

    Labels come from the DEF names (:data:`NODE_LABELS`; others 'skin'), and on the Face from
    its vertex regions, a triangle taking a region's label when 2 of its 3 corners are in it:
    ``REGION_LABELS`` (the generic head's 'ears' -> 'ear', 'interior' -> 'mouth').
    face_regions: {name: (V_face,) bool}; 'generic' (default) uses
    ``headmodel.generic.generic_regions()`` when it exists and fits the Face; None: no regions.
    Triangle order: Shapes in file order, each fan-triangulated (the order of
    ``scan_truth.npz``'s hit_triangle)."""
    Vs, Fs, Ls, k = [], [], [], 0
    for shape, m in scene.shapes():
        g = shape.geometry
        name = (g.name or shape.name or "").lower()
        label = next((lab for frag, lab in NODE_LABELS if frag in name), "skin")
        tri = g.triangles()
        labels = np.full(len(tri), label, dtype=object)
        if g.name == FACE:
            _label_face(labels, tri, len(g.points), face_regions)
        Vs.append(g.points @ m[:3, :3].T + m[:3, 3])
        Fs.append(tri + k)
        Ls.append(labels)
        k += len(g.points)
    if not Vs:
        raise ValueError("the scene has no Shapes")
    return np.concatenate(Vs), np.concatenate(Fs).astype(np.int64), np.concatenate(Ls).astype(str)


def _label_face(labels, tri, n: int, regions) -> None:
    if isinstance(regions, str):
        try:
            from headmodel.generic import generic_regions

            regions = generic_regions()
        except (ImportError, OSError, ValueError):
            return
    for region, label in REGION_LABELS:
        mask = None if regions is None else regions.get(region)
        if mask is not None and np.asarray(mask).shape == (n,):
            labels[np.asarray(mask, bool)[tri].sum(axis=1) >= 2] = label


def write_truth(truth_dir, scene, *, feature_points=None, positions=None, face_mask=None,
                scan=None, scan_file: str | None = None, settings=None, seed=None) -> Path:
    """Write a truth folder (every file atomically); returns its path.

    scene          : the true neutral head -> neutral.wrl
    feature_points : {label: FeaturePoint} and/or positions {label: (3,) mm} -> feature_points.json
    face_mask      : (V_face,) bool or vertex indices -> face_mask.npy
    scan           : the ScanResult of the subject's scan, with scan_file its path relative to
                     the subject folder (e.g. 'scan/neutral.ply') and the ScannerSettings and
                     seed that made it -> scan_pose.json and scan_truth.npz
    """

    root = Path(truth_dir)
    root.mkdir(parents=True, exist_ok=True)
    vrml97.write(scene, root / "neutral.wrl")
    if feature_points or positions:
        pts = dict(feature_points or {})
        pos = positions if positions is not None else feature_point_positions(scene, pts)
        write_feature_points(root / "feature_points.json", pts,
                             extra={"units": "mm", "positions": {k: [float(x) for x in v] for k, v in pos.items()}})
    if face_mask is not None:
        with atomic_path(root / "face_mask.npy") as tmp:
            np.save(tmp, np.asarray(face_mask), allow_pickle=False)
    if scan is not None:
        meta = {"unit": scan.unit, "model_to_scan": scan.pose.tolist(),
                "scan_to_model": np.linalg.inv(scan.pose).tolist(), "scan": scan_file,
                "n_points": int(len(scan.points)), "n_outliers": int(scan.is_outlier.sum()),
                "seed": seed if isinstance(seed, (int, type(None))) else None,
                "scanner": asdict(settings) if settings is not None else None}
        atomic_write_text(root / "scan_pose.json", json.dumps(meta, indent=1) + "\n")
        with atomic_path(root / "scan_truth.npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, hit_triangle=scan.hit_triangle, is_outlier=scan.is_outlier)
    return root


def read_truth(truth_dir) -> Truth:
    """Read a truth folder; InputError naming the file when something is wrong."""

    root = Path(truth_dir)
    if not root.is_dir():
        raise InputError("not a truth folder (expected a directory with neutral.wrl)", path=root)
    wrl = root / "neutral.wrl"
    if not wrl.is_file():
        raise InputError("the truth folder has no neutral.wrl", path=root)
    scene = vrml97.read(wrl)
    if FACE not in scene.names():
        raise InputError(f"the true head has no IndexedFaceSet DEF {FACE}", path=wrl)
    positions, points = {}, {}
    fp = root / "feature_points.json"
    if fp.is_file():
        data = read_json(fp)
        positions = {k: _vec(v, fp, k) for k, v in (data.get("positions") or {}).items()}
        if data.get("points"):
            try:
                points = read_feature_points(fp)
            except ValueError as e:
                raise InputError(str(e)) from None
    mask = None
    if (root / "face_mask.npy").is_file():
        try:
            raw = np.load(root / "face_mask.npy", allow_pickle=False)
        except (OSError, ValueError) as e:
            raise InputError(f"not a numpy array file ({e})", path=root / "face_mask.npy") from None
        mask = as_mask(raw, len(scene.node(FACE).points), root / "face_mask.npy")
    pose, scan_path, outlier = None, None, None
    sp = root / "scan_pose.json"
    if sp.is_file():
        data = read_json(sp)
        pose = as_matrix(data.get("model_to_scan"), sp, "model_to_scan")
        if data.get("scan"):
            scan_path = (root.parent / data["scan"]).resolve()
        if (root / "scan_truth.npz").is_file():
            with np.load(root / "scan_truth.npz", allow_pickle=False) as z:
                outlier = z["is_outlier"].astype(bool) if "is_outlier" in z else None
    return Truth(root, scene, positions, points, mask, pose, scan_path, outlier)


def as_mask(a, n: int, where) -> np.ndarray:
    """(n,) bool from a (n,) bool mask or an array of vertex indices below n."""
    a = np.asarray(a)
    if a.dtype == bool:
        if a.shape != (n,):
            raise InputError(f"face mask has {a.size} entries for a Face of {n} vertices", path=where)
        return a
    if not np.issubdtype(a.dtype, np.integer) or a.ndim != 1 or (a.size and (a.min() < 0 or a.max() >= n)):
        raise InputError(f"face mask must be (V,) bool or vertex indices below {n}", path=where)
    out = np.zeros(n, bool)
    out[a] = True
    return out


def read_json(path: Path) -> dict:
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"not readable JSON ({e})", path=path) from None
    if not isinstance(data, dict):
        raise InputError("expected a JSON object", path=path)
    return data


def as_matrix(value, path, key: str) -> np.ndarray:
    """An invertible (4, 4) float64 matrix from nested lists; InputError otherwise."""
    try:
        M = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        M = np.zeros(0)
    if M.shape != (4, 4) or not np.isfinite(M).all() or abs(np.linalg.det(M[:3, :3])) < 1e-15:
        raise InputError(f"{key} must be an invertible 4 x 4 matrix of numbers", path=path)
    return M


def _vec(value, path, label) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(f"positions[{label!r}] must be [x, y, z] in mm", path=path)
    return v
