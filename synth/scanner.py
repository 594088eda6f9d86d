"""A simulated range scanner: rays cast with open3d's RaycastingScene against a whole head.

Two geometries, both in a scanner frame with y up (the head's pose is drawn relative to it):

- ``cylindrical``: a Cyberware-like head scanner.  A vertical line sensor at radius R turns
  about the scanner's vertical axis (the y axis, through the origin); every ray is horizontal,
  pointing at the axis.  Grid (rows = heights from the top, columns = angles).
- ``structured_light``: one projector/camera pair in front of the face.  A pinhole camera at
  (0, 0, distance) looks along -z; rays go through the pixel centres.  Grid = the image.

The head's bounding-box centre is placed at the origin (plus a random shift) after a random
rotation; every return is then degraded the way real scanners degrade it: depth noise along
the ray, grazing-angle dropout, label dropout (hair scatters the laser, the mouth interior is
dark, the cornea is specular), triangulation shadows and a few outliers.

Missing data in concavities (ear folds, nostrils, under the chin) is not painted on by a
heuristic: it comes from *triangulation shadowing*.  A triangulation scanner only measures a
point that both the light source and the camera see, so every hit is tested for a clear line
of sight to the second optical centre: for ``cylindrical`` two cameras beside the laser at
±``triangulation_deg`` (the two mirrors of a Cyberware head), the point kept if either sees
it; for ``structured_light`` the projector, ``baseline_mm`` to the camera's +x side.  Deep
folds fail this test, and rays that reach them graze their walls (grazing dropout).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.errors import InputError
from synth import _scan_core
from synth._scan_core import ScanResult
from subject.manifest import UNIT_MM

__all__ = ["ScannerSettings", "ScanResult", "scan", "KINDS", "LABEL_DROPOUT"]

KINDS = ("cylindrical", "structured_light")
# triangle label -> the ScannerSettings field giving the chance that a hit on it is lost
LABEL_DROPOUT = {"hair": "hair_dropout", "mouth": "mouth_dropout", "teeth": "mouth_dropout",
                 "tongue": "mouth_dropout", "eye": "eye_dropout", "ear": "ear_dropout"}


@dataclass(frozen=True)
class ScannerSettings:
    """Everything the simulated scanner does; each field has a default and a line below."""

    kind: str = "cylindrical"
    """'cylindrical' (rotating vertical line sensor) or 'structured_light' (one frontal view)."""
    radius_mm: float = 300.0
    """cylindrical: distance of the line sensor from the rotation axis."""
    angular_step_deg: float = 0.5
    """cylindrical: rotation between two columns (720 columns a turn)."""
    vertical_step_mm: float = 0.7
    """cylindrical: height between two rows; rows cover the posed head's whole height."""
    triangulation_deg: float = 15.0
    """cylindrical: angle at the axis between the laser and each of its two cameras."""
    distance_mm: float = 600.0
    """structured_light: camera distance from the head centre, on +z."""
    image_size: tuple[int, int] = (1024, 1024)
    """structured_light: camera pixels (width, height)."""
    fov_deg: float = 33.0
    """structured_light: the camera's vertical field of view in degrees (square pixels)."""
    baseline_mm: float = 150.0
    """structured_light: projector offset from the camera along +x."""
    noise_mm: float = 0.2
    """Gaussian depth noise sigma along each ray, in mm."""
    grazing_max_deg: float = 75.0
    """Returns whose incidence angle (ray vs surface normal) exceeds this are all lost."""
    grazing_ramp_deg: float = 10.0
    """Below grazing_max_deg the loss probability ramps linearly from 0 over this many degrees."""
    shadowing: bool = True
    """Drop hits the triangulation camera (cylindrical) or projector (structured) cannot see."""
    hair_dropout: float = 0.9
    """Fraction of hits on 'hair' triangles lost (hair scatters the light)."""
    mouth_dropout: float = 1.0
    """Fraction of hits on 'mouth', 'teeth', 'tongue' triangles (mouth interior) lost."""
    eye_dropout: float = 0.5
    """Fraction of hits on 'eye' triangles lost (specular cornea)."""
    ear_dropout: float = 0.3
    """Fraction of hits on 'ear' triangles lost (folds, on top of shadowing)."""
    outlier_fraction: float = 0.002
    """Fraction of the output points that are outliers: a return at a wrong depth on its ray."""
    outlier_offset_mm: tuple[float, float] = (5.0, 80.0)
    """Outlier depth error range: uniform in this range, toward or away from the sensor."""
    max_pose_deg: float = 15.0
    """Random head rotation: yaw, pitch and roll each uniform in +-this, about the head centre."""
    max_shift_mm: float = 10.0
    """Random head displacement from the scanner's centre, uniform in +-this per axis."""
    unit: str | None = None
    """Unit of the output coordinates; None draws one from unit_choices."""
    unit_choices: tuple[str, ...] = ("mm", "cm", "m")
    """Units drawn from when unit is None."""
    output: str = "points"
    """'points' (a point cloud) or 'mesh' (the triangulated range grid)."""
    normals: str = "estimate"
    """'estimate' (points: k-NN PCA; mesh: range-mesh normals; oriented to the sensor) or 'none'."""
    normal_knn: int = 16
    """Neighbours for point-cloud normal estimation."""
    colors: bool = True
    """Sample a colour per point from the texture or vertex colours when the caller gives them."""
    discontinuity_ratio: float = 8.0
    """Range mesh: drop triangles whose depth range exceeds this many grid spacings."""

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise InputError(f"scanner settings: {what}")

        need(self.kind in KINDS, f"kind must be one of {', '.join(KINDS)} (got {self.kind!r})")
        need(self.output in ("points", "mesh"), f"output must be 'points' or 'mesh' (got {self.output!r})")
        need(self.normals in ("estimate", "none"), f"normals must be 'estimate' or 'none' (got {self.normals!r})")
        for name in ("radius_mm", "angular_step_deg", "vertical_step_mm", "distance_mm", "fov_deg",
                     "grazing_ramp_deg", "discontinuity_ratio"):
            need(getattr(self, name) > 0, f"{name} must be > 0")
        for name in ("noise_mm", "triangulation_deg", "max_pose_deg", "max_shift_mm", "baseline_mm"):
            need(getattr(self, name) >= 0, f"{name} must be >= 0")
        for name in ("hair_dropout", "mouth_dropout", "eye_dropout", "ear_dropout"):
            need(0 <= getattr(self, name) <= 1, f"{name} must lie in [0, 1]")
        need(0 <= self.outlier_fraction < 1, "outlier_fraction must lie in [0, 1)")
        need(0 < self.outlier_offset_mm[0] <= self.outlier_offset_mm[1], "outlier_offset_mm must be 0 < lo <= hi")
        need(0 < self.grazing_max_deg <= 90, "grazing_max_deg must lie in (0, 90]")
        need(self.triangulation_deg < 80, "triangulation_deg must be < 80")
        need(self.fov_deg < 170, "fov_deg must be < 170")
        need(len(self.image_size) == 2 and min(self.image_size) >= 2, "image_size must be (width, height) >= 2")
        need(self.normal_knn >= 3, "normal_knn must be >= 3")
        units = self.unit_choices if self.unit is None else (self.unit,)
        need(len(units) > 0 and all(u in UNIT_MM for u in units),
             f"units must be among {', '.join(UNIT_MM)} (got {', '.join(units) or 'none'})")


def scan(V, F, settings: ScannerSettings | None = None, *, seed: int | np.random.Generator = 0,
         vertex_colors=None, uv=None, uv_faces=None, texture=None, labels=None) -> ScanResult:
    """Scan a head mesh given in model coordinates (mm, y up, face toward +z).

    V : (M, 3) float64 vertices;  F : (T, 3) int64 triangles (skin, hair, eyes, teeth, ...).
    vertex_colors : (M, 3) float in [0, 1], or None
    uv (K, 2) float64 + uv_faces (T, 3) int64 + texture (H, W, 3|4) uint8 or float [0, 1]:
        a texture to sample the colour from (bilinear, v up), or None
    labels : (T,) str per triangle ('hair', 'mouth', 'teeth', 'tongue', 'eye', 'ear', anything
        else for no dropout), or None
    seed : an int or a ``numpy.random.Generator``; the same seed gives the same scan.
    """

    s = settings or ScannerSettings()
    V, F = _check_mesh(V, F)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    drop = _label_dropout(labels, len(F), s)
    return _scan_core.run(V, F, s, rng, drop, _color_source(V, F, vertex_colors, uv, uv_faces, texture))


def _check_mesh(V, F) -> tuple[np.ndarray, np.ndarray]:
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) < 3:
        raise ValueError(f"V must be (M, 3) with M >= 3, got shape {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise ValueError(f"F must be (T, 3) with T > 0, got shape {F.shape}")
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"F indices must lie in [0, {len(V)})")
    if not np.isfinite(V).all():
        raise ValueError("V has non-finite coordinates")
    return V, F


def _label_dropout(labels, n_tri: int, s: ScannerSettings) -> np.ndarray:
    """(T,) float64 chance that a hit on each triangle is lost because of its label."""
    out = np.zeros(n_tri)
    if labels is None:
        return out
    labels = np.asarray(labels).astype(str)
    if labels.shape != (n_tri,):
        raise ValueError(f"labels must be (T,) = ({n_tri},), got shape {labels.shape}")
    for label, fld in LABEL_DROPOUT.items():
        out[labels == label] = getattr(s, fld)
    return out


def _color_source(V, F, vertex_colors, uv, uv_faces, texture):
    """Colour source as (kind, arrays): ('vertex', (M, 3)), ('texture', ...) or None."""
    if texture is not None:
        if uv is None or uv_faces is None:
            raise ValueError("a texture needs uv (K, 2) and uv_faces (T, 3)")
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        uv_faces = np.asarray(uv_faces, dtype=np.int64)
        if uv_faces.shape != F.shape or uv_faces.min() < 0 or uv_faces.max() >= len(uv):
            raise ValueError(f"uv_faces must be (T, 3) = {F.shape} indices into uv")
        tex = np.asarray(texture)
        tex = tex / 255.0 if tex.dtype == np.uint8 else tex.astype(np.float64)
        if tex.ndim != 3 or tex.shape[2] not in (3, 4):
            raise ValueError(f"texture must be (H, W, 3|4), got shape {tex.shape}")
        return ("texture", uv, uv_faces, tex[:, :, :3])
    if vertex_colors is not None:
        c = np.asarray(vertex_colors, dtype=np.float64)
        if c.shape != V.shape:
            raise ValueError(f"vertex_colors must be (M, 3) = {V.shape}, got {c.shape}")
        return ("vertex", c)
    return None
