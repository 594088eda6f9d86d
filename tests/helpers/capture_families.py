"""Expression captures from motion families the generic ADT does not contain (issue 17).

A rigid hinge jaw (``hinge_case``): the lower face (a smooth weight built from the head's
geometry, not from any ADT table) turns about a random pivot behind the cheek and a random,
slightly tilted axis, by an angle that is a nonlinear function of the open_jaw amplitude (a
power law).  A lip corner pulled along a curved path (``lip_corner_case``): the skin round
the left mouth corner (a weight from the distance to it) moves along a quadratic path whose
progress is a power law of the stretch_l_cornerlip amplitude: no rigid part at all.
The neutral is the generic head smoothly reshaped per seed and is taken as perfectly fitted,
so what is measured is the registration of the captures alone.  Captures are posed, noisy
range scans (bench/_synthetic_scan.range_scan), the neutral scan too.

Shared by tests/adt_synthesis/test_capture_family_registration.py and
bench/capture_registration_study.py.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from _synthetic_scan import range_scan, smooth_deformation  # noqa: E402
from helpers.skin_textures import skin_texture  # noqa: E402

__all__ = ["HingeJaw", "LipCorner", "CaptureCase", "FamilyCapture", "jaw_weight", "random_hinge",
           "hinge_displacement", "corner_weight", "random_lip_corner", "lip_corner_displacement", "hinge_case",
           "lip_corner_case", "register_family_case", "OPEN_JAW_MAX", "STRETCH_MAX", "reshaped_generic",
           "family_case"]

OPEN_JAW_MAX = 1080.0          # the synthetic subjects' open_jaw capture range (FAP units)
STRETCH_MAX = 180.0            # the accuracy subject's stretch_l_cornerlip capture (FAP units)


@dataclass(frozen=True)
class HingeJaw:
    """pivot (3,) mm; axis (3,) unit; angle(a) = max_angle * (a / OPEN_JAW_MAX) ** power rad."""

    pivot: np.ndarray
    axis: np.ndarray
    max_angle: float
    power: float

    def angle(self, amplitude: float) -> float:
        return self.max_angle * (max(amplitude, 0.0) / OPEN_JAW_MAX) ** self.power


@dataclass(frozen=True)
class LipCorner:
    """The left lip corner's path: at amplitude a its progress is s = (a / STRETCH_MAX) ** power
    and it moves by s * along + s**2 * bend (mm, (3,) each); the skin within ``radius`` mm of
    ``corner`` (3,) follows by a weight falling to 0 there (``corner_weight``)."""

    corner: np.ndarray
    radius: float
    along: np.ndarray
    bend: np.ndarray
    power: float

    def path(self, amplitude: float) -> np.ndarray:
        s = (max(amplitude, 0.0) / STRETCH_MAX) ** self.power
        return s * self.along + s * s * self.bend


@dataclass
class FamilyCapture:
    """amplitude (FAP units); scan: a ScanCloud (mm, posed); true_displacement (V, 3) mm of
    the Face in the model's frame."""

    amplitude: float
    scan: object
    true_displacement: np.ndarray


@dataclass
class CaptureCase:
    """scene: the neutral (its Face exact); feature_points; fapu (mm); neutral_scan: a ScanCloud;
    scan_to_model (4, 4): the neutral scan's pose; captures: [FamilyCapture]; motion: HingeJaw
    or LipCorner; key: the FAP the captures are of; truth: amplitude -> (V, 3) the Face's true
    displacement in the world (mm)."""

    scene: object
    feature_points: dict
    fapu: dict
    neutral_scan: object
    scan_to_model: np.ndarray
    captures: list
    motion: object
    key: str
    truth: object


def _smooth(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _diffuse(w: np.ndarray, F: np.ndarray, rounds: int) -> np.ndarray:
    """w (V,) averaged with its one-ring ``rounds`` times (a soft border a few rings wide)."""
    import scipy.sparse as sp

    n = len(w)
    E = np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    A = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n)).tocsr()
    A = ((A + A.T) > 0).astype(np.float64) + sp.identity(n)
    A = sp.diags(1.0 / np.asarray(A.sum(axis=1)).ravel()) @ A
    for _ in range(rounds):
        w = A @ w
    return w


def jaw_weight(V: np.ndarray, F: np.ndarray, feature_points: dict) -> np.ndarray:
    """(V,) in [0, 1]: 1 on the chin, lower lip and jaw, 0 above the mouth line and behind
    the jaw angle, with a border a few rings wide.  V (V, 3) mm, F (m, 3) int.

    The mouth line runs through the lip contact (feature point 2.2) at the corners' height
    and rises backwards (the jaw line); the weight fades under the chin into the neck."""
    mouth = V[feature_points["2.2"].vertex]
    corner_z = V[feature_points["8.3"].vertex][2]
    chin = V[feature_points["2.1"].vertex]
    y_line = mouth[1] + 0.35 * np.maximum(corner_z - V[:, 2], 0.0)
    below = V[:, 1] < y_line
    front = _smooth((V[:, 2] - (corner_z - 75.0)) / 20.0)
    neck = 1.0 - _smooth((chin[1] - V[:, 1] - 5.0) / 25.0) * _smooth((chin[2] - 25.0 - V[:, 2]) / 20.0)
    w = below * front * neck
    return np.clip(_diffuse(w, F, 2), 0.0, 1.0)


def random_hinge(rng: np.random.Generator, V: np.ndarray, feature_points: dict) -> HingeJaw:
    """A hinge behind the cheek, where a condyle sits: pivot 80-100 mm behind and 45-65 mm
    above the lip contact, axis left-right tilted up to 8 degrees, 0.15-0.25 rad at
    OPEN_JAW_MAX (the chin 17-30 mm along its arc), power 0.6-1.6."""
    from scipy.spatial.transform import Rotation

    mouth = V[feature_points["2.2"].vertex]
    pivot = mouth + np.array([0.0, rng.uniform(45.0, 65.0), -rng.uniform(80.0, 100.0)])
    tilt = Rotation.from_rotvec(np.r_[0.0, rng.uniform(-1, 1), rng.uniform(-1, 1)] * np.radians(8.0))
    return HingeJaw(pivot, tilt.apply([1.0, 0.0, 0.0]), float(rng.uniform(0.15, 0.25)),
                    float(rng.uniform(0.6, 1.6)))


def hinge_displacement(V: np.ndarray, weight: np.ndarray, hinge: HingeJaw, amplitude: float) -> np.ndarray:
    """(V, 3) mm: each point of V (V, 3) turned about the hinge by weight (V,) times its angle
    at ``amplitude`` (the jaw opens downwards: a positive angle about +x moves the chin down)."""
    from scipy.spatial.transform import Rotation

    th = hinge.angle(amplitude)
    R = Rotation.from_rotvec(hinge.axis[None] * (weight * th)[:, None]).as_matrix()
    rel = V - hinge.pivot
    return np.einsum("nij,nj->ni", R, rel) - rel


def corner_weight(V: np.ndarray, F: np.ndarray, lip: LipCorner) -> np.ndarray:
    """(V,) in [0, 1]: 1 at the lip corner, falling smoothly to 0 at ``lip.radius`` mm from
    it (half as far behind it, where the cheek turns back), a border a few rings wide."""
    rel = V - lip.corner
    rel[:, 2] = np.where(rel[:, 2] < 0.0, 2.0 * rel[:, 2], rel[:, 2])
    return np.clip(_diffuse(_smooth(1.0 - np.linalg.norm(rel, axis=1) / lip.radius), F, 2), 0.0, 1.0)


def random_lip_corner(rng: np.random.Generator, V: np.ndarray, feature_points: dict) -> LipCorner:
    """The left corner (feature point 8.3) pulled out, up and back by 7-11 mm at STRETCH_MAX,
    its path bent by 2-5 mm up or down and back (a quadratic in the progress), the skin
    following within 22-32 mm, the progress a power law of the amplitude (0.6-1.6)."""
    corner = V[feature_points["8.3"].vertex]
    d = np.array([1.0, rng.uniform(0.1, 0.6), -rng.uniform(0.2, 0.5)])
    bend = np.array([0.0, rng.choice([-1.0, 1.0]), -rng.uniform(0.3, 1.0)])
    return LipCorner(corner, float(rng.uniform(22.0, 32.0)), d / np.linalg.norm(d) * rng.uniform(7.0, 11.0),
                     bend / np.linalg.norm(bend) * rng.uniform(2.0, 5.0), float(rng.uniform(0.6, 1.6)))


def lip_corner_displacement(V: np.ndarray, weight: np.ndarray, lip: LipCorner, amplitude: float) -> np.ndarray:
    """(V, 3) mm: each point of V (V, 3) moved by weight (V,) times the corner's path at
    ``amplitude``."""
    return weight[:, None] * lip.path(amplitude)[None]


def _scan_cloud(V, F, *, seed, pose_deg, n_points, noise_mm, texture=None):
    from fitting.scan.cleaning import ScanCloud

    P, N, pose, C = range_scan(V, F, n_points=n_points, noise_mm=noise_mm, pose_deg=pose_deg, seed=seed,
                               texture=texture)
    return ScanCloud(P, N, colors=C), pose


def reshaped_generic(rng):
    """(scene, feature points): the generic head smoothly reshaped (3 mm), every mesh alike."""
    from headmodel.generic import load_generic_head

    scene, fps = load_generic_head()
    scene = scene.copy()
    shape_seed = int(rng.integers(1 << 30))
    for name, ifs in scene.meshes().items():
        M = scene.world_matrix(name)
        W = ifs.points @ M[:3, :3].T + M[:3, 3]
        W = smooth_deformation(W, seed=shape_seed, amplitude_mm=3.0)
        Mi = np.linalg.inv(M)
        ifs.points = W @ Mi[:3, :3].T + Mi[:3, 3]
    return scene, fps


def family_case(seed, rng, scene, fps, motion, key, truth, amplitudes, scan):
    """CaptureCase: the neutral scan (pose up to 3 degrees) and one capture scan per amplitude
    (pose up to scan["capture_pose_deg"] from the neutral's), ``truth`` a -> (V, 3) world mm."""
    from headmodel.feature_points import scene_fapu

    V = scene.world_points("Face")
    F = scene.node("Face").triangles()
    n_points, noise_mm = scan["n_points"], scan["noise_mm"]
    pose0 = rng.uniform(-3.0, 3.0, 3)
    # its own generator, so the untextured cases stay what they were
    tex = skin_texture(V, F, scan["texture"], seed + 7919) if scan.get("texture") else None
    neutral_scan, pose = _scan_cloud(V, F, seed=seed * 101, pose_deg=pose0, n_points=n_points, noise_mm=noise_mm,
                                     texture=tex)
    captures = []
    Mi = np.linalg.inv(scene.world_matrix("Face"))
    for k, a in enumerate(amplitudes):
        D = truth(a)
        pose_k = pose0 + rng.uniform(-1.0, 1.0, 3) * scan["capture_pose_deg"] / np.sqrt(3.0)
        cloud, _ = _scan_cloud(V + D, F, seed=seed * 101 + k + 1, pose_deg=pose_k, n_points=n_points,
                               noise_mm=noise_mm, texture=tex)
        captures.append(FamilyCapture(float(a), cloud, D @ Mi[:3, :3].T))
    return CaptureCase(scene, fps, scene_fapu(scene, fps), neutral_scan, np.linalg.inv(pose), captures, motion,
                       key, truth)


def hinge_case(seed: int, amplitudes=(360.0, 720.0, 1080.0), *, n_points: int = 120_000,
               noise_mm: float = 0.2, capture_pose_deg: float = 10.0, texture: str | None = None) -> CaptureCase:
    """One subject of the hinge family: the generic head reshaped by ``seed``, its neutral
    scan (pose up to 3 degrees) and one open_jaw capture scan per amplitude (pose up to
    ``capture_pose_deg`` from the neutral's), noise ``noise_mm`` along the rays; with
    ``texture`` (helpers.skin_textures.TEXTURES) the scans are coloured by a skin texture
    that moves with the skin."""
    rng = np.random.default_rng(seed)
    scene, fps = reshaped_generic(rng)
    V = scene.world_points("Face")
    hinge = random_hinge(rng, V, fps)
    w = jaw_weight(V, scene.node("Face").triangles(), fps)
    return family_case(seed, rng, scene, fps, hinge, "open_jaw", lambda a: hinge_displacement(V, w, hinge, a), amplitudes,
                 {"n_points": n_points, "noise_mm": noise_mm, "capture_pose_deg": capture_pose_deg,
                  "texture": texture})


def lip_corner_case(seed: int, amplitudes=(60.0, 120.0, 180.0), *, n_points: int = 120_000,
                    noise_mm: float = 0.2, capture_pose_deg: float = 10.0, texture: str | None = None) -> CaptureCase:
    """One subject of the lip-corner family (:class:`LipCorner`), scanned as ``hinge_case``;
    the captures are of stretch_l_cornerlip."""
    rng = np.random.default_rng(seed)
    scene, fps = reshaped_generic(rng)
    V = scene.world_points("Face")
    lip = random_lip_corner(rng, V, fps)
    w = corner_weight(V, scene.node("Face").triangles(), lip)
    return family_case(seed, rng, scene, fps, lip, "stretch_l_cornerlip", lambda a: lip_corner_displacement(V, w, lip, a),
                 amplitudes, {"n_points": n_points, "noise_mm": noise_mm, "capture_pose_deg": capture_pose_deg,
                              "texture": texture})


def register_family_case(case, **options) -> list[dict]:
    """Per capture of a :class:`CaptureCase`, registered as the pipeline does it (from the
    motion family of its FAP, against the neutral scan registered the same way): amplitude, the
    registered displacement (V, 3) of the Face (its local frame), errors (mm), scan-to-fit
    median (mm) over the scan the skin covers and over the face's, the covered share,
    registration used, seconds.  ``options``: RegistrationOptions changes for every
    registration (the neutral scan's included)."""
    from adt_synthesis.prior_family import motion_prior
    from adt_synthesis.registration import register_scan
    from headmodel import adt as adt_mod
    from headmodel.faps import fap_number
    from headmodel.generic import generic_dir, generic_regions

    regions = generic_regions()
    face = regions["face"]
    V0 = case.scene.node("Face").points
    generic = adt_mod.read(generic_dir() / "generic_head.adt")

    def reg(scan, prior=None, **more):
        return register_scan(case.scene, scan, rigid_mask=regions["rigid"], scan_to_model_guess=case.scan_to_model,
                             feature_points=case.feature_points, prior=prior, **{**options, **more})

    base, out = {}, []
    for cap in case.captures:
        t = time.perf_counter()
        prior = motion_prior(generic, fap_number(case.key), case.key, cap.amplitude, V0, case.fapu)
        r = reg(cap.scan, prior)
        mode = r.metrics["registration"]
        if mode not in base:
            base[mode] = reg(case.neutral_scan, mode=mode).points["Face"]
        got = r.points["Face"] - base[mode]
        err = np.linalg.norm(got - cap.true_displacement, axis=1)
        moving = face & (np.linalg.norm(cap.true_displacement, axis=1) > 0.5)
        out.append({"amplitude": cap.amplitude, "displacement": got, "mean_error_mm": float(err[face].mean()),
                    "moving_mean_error_mm": float(err[moving].mean()),
                    "true_motion_max_mm": float(np.linalg.norm(cap.true_displacement, axis=1).max()),
                    "scan_to_fit_median_mm": float(r.metrics["scan_to_fit_mm"]["median"]),
                    "scan_to_face_median_mm": float(r.metrics["scan_to_face_mm"]["median"]),
                    "scan_covered_share": float(r.metrics["scan_covered_share"]),
                    "registration": mode, "rest": r.metrics.get("rest_on_capture"),
                    "prior_fit": r.metrics.get("prior_fit"), "coverage": r.metrics.get("coverage"),
                    "texture_flow": r.metrics.get("texture_flow"), "skin_marks": r.metrics.get("skin_marks"),
                    "seconds": time.perf_counter() - t})
    return out


def between_captures(case, rows: list[dict], *, step: float = 30.0) -> dict:
    """How the piecewise-linear table through the registered captures follows the true motion
    between and at the captures, against the best table with the same borders.

    The table is what the synthesizer fits (adt_synthesis.intervals: borders placed from the
    captured motion, least squares through the captures); the best is the least-squares table
    through the true motion at every ``step`` FAP units up to the largest capture (the
    reference of bench/measure_adt_accuracy.py).  Errors: mean |table - truth| over the face
    region and over the amplitudes, mm; ``ratio`` = table / best.
    """
    from adt_synthesis.intervals import best_piecewise_error, choose_borders, evaluate_piecewise, fit_displacements
    from headmodel.generic import generic_regions

    face = generic_regions()["face"]
    amps = np.array([r["amplitude"] for r in rows])
    motion = np.stack([r["displacement"] for r in rows])[:, face]
    borders = choose_borders(amps, bidirectional=False, motion=motion)
    table = fit_displacements(amps, motion, borders, 1.0)       # the FAPU cancels out of fit and use
    dense = np.arange(step, amps.max() + step / 2, step)
    Mi = np.linalg.inv(case.scene.world_matrix("Face"))
    truth = np.stack([case.truth(a) @ Mi[:3, :3].T for a in dense])[:, face]
    got = np.linalg.norm(evaluate_piecewise(dense, borders, table, 1.0) - truth, axis=2).mean(axis=1)
    best = best_piecewise_error(dense, truth, borders, 1.0)
    return {"borders": borders.tolist(), "table_mm": float(got.mean()), "best_mm": float(best.mean()),
            "ratio": float(got.mean() / best.mean())}
