"""ICT-FaceKit expressions as capture families (issue 17): a third family the generic ADT does
not contain, made from scans of real people and real expressions rather than by this project.

A subject (``ict_cases``): an ICT-FaceKit identity (the neutral plus sum_k w_k identity_modes[k],
w_k ~ N(0, 1) from the seed), centimetres -> mm, moved so its nose tip sits on the generic
head's (both are y up, looking along +z: the frames differ by a shift only).  The neutral is a
posed, noisy range scan, fitted by the pipeline's neutral fit (``fit_neutral_to_scan``): unlike
the hinge and lip families the neutral is *not* exact, the generic head is fitted to a head of
another topology.  The motions combine ICT expressions nonlinearly in the FAP amplitude
(``IctMotion``):

- open_jaw (360 / 720 / 1080): jawOpen at c_j (a / 1080) ** p plus mouthLowerDown_L and _R at
  c_l (a / 1080) ** q;
- stretch_l_cornerlip (60 / 120 / 180): mouthSmile_L saturating, c_s (1 - e^(-k t)) / (1 - e^(-k)),
  t = a / 180, plus mouthStretch_L at c_t t ** 2;
- raise_l_i_eyebrow (70 / 140 / 200): browInnerUp_L at c_i t ** p plus browOuterUp_L at c_o t ** 2;
- close_t_l_eyelid (350 / 700 / 1024): eyeBlink_L saturating plus eyeSquint_L at c_q t ** 2.

Each capture is the posed ICT mesh scanned like the other families' (bench/_synthetic_scan.range_scan,
3 views, 0.2 mm noise, up to 10 degrees further than the neutral's pose).  The truth at a
fitted-generic vertex: its closest point (barycentric) on the ICT neutral as the fit places it,
and the ICT expression displacement interpolated there (turned into the model frame).

The cases are capture_families.CaptureCase, so capture_families.register_family_case and
between_captures measure them as they do the other families.
Shared by tests/adt_synthesis/test_ict_capture_registration.py and bench/capture_registration_study.py.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from _synthetic_scan import range_scan  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from fitting.scan.cleaning import ScanCloud  # noqa: E402
from fitting.scan.fit_scan import fit_neutral_to_scan  # noqa: E402
from headmodel.feature_points import scene_fapu  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from headmodel.surface_distance import point_to_surface  # noqa: E402

from helpers.capture_families import (OPEN_JAW_MAX, STRETCH_MAX, CaptureCase, FamilyCapture, family_case,  # noqa: E402
                                      reshaped_generic)
from helpers.lip_sides import mesh_sides, slit_rims  # noqa: E402
from helpers.skin_textures import skin_texture  # noqa: E402

__all__ = ["ICT_FILE", "IctHead", "IctMotion", "load_ict", "ict_identity", "ict_displacement", "random_open_jaw",
           "random_smile_l",
           "random_brow_l", "random_blink_l",
           "ict_cases", "face_to_true_surface", "ICT_AMPLITUDES", "ict_transfer_case"]

ICT_FILE = ("ict-facekit", "ict_skin.npz")          # under the corpora folder (tests/helpers/corpora.py)
CM_TO_MM = 10.0
ICT_AMPLITUDES = {"open_jaw": (360.0, 720.0, 1080.0), "stretch_l_cornerlip": (60.0, 120.0, 180.0),
                  "raise_l_i_eyebrow": (70.0, 140.0, 200.0), "close_t_l_eyelid": (350.0, 700.0, 1024.0)}
BROW_MAX = 200.0        # the synthetic subjects' raise_l_i_eyebrow range (headmodel.makehuman.expressions)
LID_MAX = 1024.0        # close_t_l_eyelid at 1024: the lid shut


@dataclass(frozen=True)
class IctHead:
    """V (n, 3) mm, F (m, 3) int: one identity's skin, placed in the generic head's frame;
    deltas: expression name -> (n, 3) mm at full strength."""

    V: np.ndarray
    F: np.ndarray
    deltas: dict


@dataclass(frozen=True)
class IctMotion:
    """A FAP's motion as ICT expressions: at amplitude a, t = a / max_amplitude and each term
    (expression name, scale, power, saturation) has the weight scale * t ** power, or with
    saturation k > 0 scale * (1 - exp(-k t)) / (1 - exp(-k)) (fast first, then flattening)."""

    key: str
    max_amplitude: float
    terms: tuple

    def weights(self, amplitude: float) -> dict:
        t = max(amplitude, 0.0) / self.max_amplitude
        out = {}
        for name, scale, power, saturation in self.terms:
            curve = (1.0 - np.exp(-saturation * t)) / (1.0 - np.exp(-saturation)) if saturation > 0 else t ** power
            out[name] = float(scale * curve)
        return out


def load_ict(path: Path) -> dict:
    """The corpus file as arrays: neutral (n, 3) cm, F (m, 3) int (the quads split),
    identity_modes (20, n, 3) cm, deltas: expression name -> (n, 3) cm."""
    data = np.load(path)
    Q = data["polygons"]
    F = np.vstack([Q[:, [0, 1, 2]], Q[Q[:, 3] >= 0][:, [0, 2, 3]]]).astype(np.int64)
    names = [str(n) for n in data["expression_names"]]
    D = data["expression_deltas"]
    return {"neutral": data["neutral"].astype(np.float64), "F": F,
            "identity_modes": data["identity_modes"].astype(np.float64),
            "deltas": {n: D[k].astype(np.float64) for k, n in enumerate(names)}}


def ict_identity(ict: dict, rng: np.random.Generator, *, names=None) -> IctHead:
    """An ICT person: neutral + sum_k w_k identity_modes[k], w_k ~ N(0, 1), in mm, shifted so
    its nose tip (the face's foremost vertex) lies on the generic head's (feature point 9.3);
    the deltas of ``names`` (default all) in mm."""
    w = rng.standard_normal(len(ict["identity_modes"]))
    V = CM_TO_MM * (ict["neutral"] + np.einsum("k,kij->ij", w, ict["identity_modes"]))
    scene, fps = load_generic_head()
    V = V + (scene.world_points("Face")[fps["9.3"].vertex] - V[np.argmax(V[:, 2])])
    names = ict["deltas"] if names is None else names
    return IctHead(V, ict["F"], {n: CM_TO_MM * ict["deltas"][n] for n in names})


def random_open_jaw(rng: np.random.Generator) -> IctMotion:
    """open_jaw: jawOpen at 0.5-0.7 of full strength at 1080 (ICT's full jawOpen moves the chin
    42 mm; the synthetic subjects' 1080 ~25 mm), power 0.7-1.4, plus the lower lip pulled down
    (mouthLowerDown_L and _R, 0.5-1.0, power 1.5-2.5: late in the opening)."""
    cj, p = rng.uniform(0.5, 0.7), rng.uniform(0.7, 1.4)
    cl, q = rng.uniform(0.5, 1.0), rng.uniform(1.5, 2.5)
    return IctMotion("open_jaw", OPEN_JAW_MAX, (("jawOpen", cj, p, 0.0), ("mouthLowerDown_L", cl, q, 0.0),
                                                ("mouthLowerDown_R", cl, q, 0.0)))


def random_smile_l(rng: np.random.Generator) -> IctMotion:
    """stretch_l_cornerlip: the left smile saturating (mouthSmile_L 0.5-0.8 at 180, rate 1.5-3)
    and the corner stretched sideways late (mouthStretch_L 0.2-0.5, quadratic)."""
    cs, k = rng.uniform(0.5, 0.8), rng.uniform(1.5, 3.0)
    ct = rng.uniform(0.2, 0.5)
    return IctMotion("stretch_l_cornerlip", STRETCH_MAX, (("mouthSmile_L", cs, 1.0, k), ("mouthStretch_L", ct, 2.0, 0.0)))


def random_brow_l(rng: np.random.Generator) -> IctMotion:
    """raise_l_i_eyebrow: the left inner brow up (browInnerUp_L 0.6-1.0 at 200, power 0.8-1.5)
    and its outer part following late (browOuterUp_L 0.2-0.5, quadratic)."""
    ci, p = rng.uniform(0.6, 1.0), rng.uniform(0.8, 1.5)
    co = rng.uniform(0.2, 0.5)
    return IctMotion("raise_l_i_eyebrow", BROW_MAX, (("browInnerUp_L", ci, p, 0.0), ("browOuterUp_L", co, 2.0, 0.0)))


def random_blink_l(rng: np.random.Generator) -> IctMotion:
    """close_t_l_eyelid: the left lid closing, saturating (eyeBlink_L 0.8-1.0 at 1024, rate
    1-2.5), with a squint late (eyeSquint_L 0.1-0.4, quadratic): a lid sliding over the eye."""
    cb, k = rng.uniform(0.8, 1.0), rng.uniform(1.0, 2.5)
    cq = rng.uniform(0.1, 0.4)
    return IctMotion("close_t_l_eyelid", LID_MAX, (("eyeBlink_L", cb, 1.0, k), ("eyeSquint_L", cq, 2.0, 0.0)))


def ict_displacement(head: IctHead, motion: IctMotion, amplitude: float) -> np.ndarray:
    """(n, 3) mm: the ICT skin's displacement for ``motion`` at ``amplitude`` (a weighted sum of
    its expression deltas, the weights nonlinear in the amplitude)."""
    D = np.zeros_like(head.V)
    for name, w in motion.weights(amplitude).items():
        D += w * head.deltas[name]
    return D


def _scan(V, F, *, seed, pose_deg, n_points, noise_mm, texture=None):
    P, N, pose, C = range_scan(V, F, n_points=n_points, noise_mm=noise_mm, pose_deg=pose_deg, seed=seed,
                               texture=texture)
    return ScanCloud(P, N, colors=C), pose


def _read_at_fit(head: IctHead, fit, to_model: np.ndarray, fps=None):
    """(dist (n,) mm, truth_for): each fitted Face vertex's distance to the ICT skin placed by
    ``to_model`` (4, 4) (ICT frame -> model), and truth_for(motion) -> (a -> (n, 3) the ICT
    displacement at those closest points, in the model frame).  With the generic head's
    feature points ``fps``, a lips vertex takes its closest point on its own lip only
    (:mod:`helpers.lip_sides`): across a shut mouth the closest point may be on the other
    lip, and a jaw opening read that way keeps the mouth shut."""
    Vi = transform_points(to_model, head.V)
    Vf = fit.scene.world_points("Face")
    dist, _, tri, bary = point_to_surface(Vf, Vi, head.F)
    if fps is not None:
        upper, lower = slit_rims(Vi, head.F, Vf[fps["2.2"].vertex])
        zone = generic_regions()["lips"]
        side = mesh_sides(Vf, fit.scene.node("Face").triangles(), fps["2.2"].vertex, fps["2.3"].vertex)
        tri_side = np.sign(mesh_sides(Vi, head.F, upper, lower)[head.F].sum(axis=1))
        for s in (1, -1):
            ids, faces = np.flatnonzero(zone & (side == s)), np.flatnonzero(tri_side == s)
            if len(ids) and len(faces):
                d, _, t, b = point_to_surface(Vf[ids], Vi, head.F[faces])
                dist[ids], tri[ids], bary[ids] = d, faces[t], b
    corners, R = head.F[tri], to_model[:3, :3]

    def truth_for(motion):
        def truth(a):
            return np.einsum("nk,nkj->nj", bary, ict_displacement(head, motion, a)[corners]) @ R.T
        return truth
    return dist, truth_for


def ict_cases(seed: int, ict: dict, *, motions=("open_jaw", "stretch_l_cornerlip"), amplitudes=None,
              n_points: int = 120_000, noise_mm: float = 0.2, capture_pose_deg: float = 10.0,
              texture: str | None = None) -> tuple[list, dict]:
    """[CaptureCase], one per motion of ``motions``, all on one ICT identity of ``seed`` and its
    fitted neutral (the neutral scan posed up to 3 degrees, fitted once; every capture scan up
    to ``capture_pose_deg`` further).  ict: :func:`load_ict`; amplitudes: key -> FAP amplitudes
    (default ICT_AMPLITUDES).  Each case's ``truth(a)`` is the (V, 3) world-mm displacement of
    the fitted Face at its closest points on the ICT neutral; ``fit_seconds`` and the neutral
    fit's face scan-to-fit median are kept on the first case's ``motion`` record below."""
    rng = np.random.default_rng(seed)
    makers = {"open_jaw": random_open_jaw, "stretch_l_cornerlip": random_smile_l}
    drawn = {key: makers[key](rng) for key in ("open_jaw", "stretch_l_cornerlip")}  # every seed draws both
    # the brow and the lid from a generator of their own: the first two families' people,
    # motions and scans stay what they were before these were added
    more = np.random.default_rng([seed, 17])
    drawn.update(raise_l_i_eyebrow=random_brow_l(more), close_t_l_eyelid=random_blink_l(more))
    head = ict_identity(ict, rng, names=sorted({t[0] for m in drawn.values() for t in m.terms}))
    pose0 = rng.uniform(-3.0, 3.0, 3)
    tex = skin_texture(head.V, head.F, texture, seed + 7919) if texture else None
    neutral_scan, pose = _scan(head.V, head.F, seed=seed * 101, pose_deg=pose0, n_points=n_points, noise_mm=noise_mm,
                               texture=tex)
    generic, fps = load_generic_head()
    t = time.perf_counter()
    fit = fit_neutral_to_scan(generic, fps, replace(neutral_scan, colors=None), face_mask=generic_regions()["face"])
    fit_seconds = time.perf_counter() - t
    scene = fit.scene
    # the ICT skin where the fit put the neutral scan: ICT frame -> scan -> model
    to_model = fit.scan_to_model @ pose
    dist, truth_for = _read_at_fit(head, fit, to_model)

    Mi = np.linalg.inv(scene.world_matrix("Face"))
    fapu = scene_fapu(scene, fps)
    cases = []
    for m_index, key in enumerate(motions):
        motion, truth = drawn[key], truth_for(drawn[key])
        amps = (amplitudes or ICT_AMPLITUDES)[key]
        captures = []
        for k, a in enumerate(amps):
            pose_k = pose0 + rng.uniform(-1.0, 1.0, 3) * capture_pose_deg / np.sqrt(3.0)
            cloud, _ = _scan(head.V + ict_displacement(head, motion, a), head.F,
                             seed=seed * 101 + 10 * m_index + k + 1, pose_deg=pose_k, n_points=n_points,
                             noise_mm=noise_mm, texture=tex)
            captures.append(FamilyCapture(float(a), cloud, truth(a) @ Mi[:3, :3].T))
        cases.append(CaptureCase(scene, fps, fapu, neutral_scan, fit.scan_to_model, captures, motion, key, truth))
    def surface(motion, a):
        # the true capture surface in the model frame, for how near the registration lies to it
        return transform_points(to_model, head.V + ict_displacement(head, motion, a)), head.F

    info = {"fit_seconds": fit_seconds, "neutral_fit_to_truth_mm": dist, "true_surface": surface,
            "neutral_scan_to_fit_median_mm": float(fit.metrics["scan_to_fit_mm"]["median"])}
    return cases, info


def face_to_true_surface(case, fit: dict, row: dict) -> float:
    """mm: the median distance of the registered face region (the fitted neutral plus the
    row's displacement (V, 3) local mm, a register_family_case row) to the true capture
    surface (the posed ICT skin) at the row's amplitude.  Unlike the registration's own
    scan-to-fit median it ignores scan the model has no skin for (the ICT neck below the
    generic Face's cut, ~35 % of the scan), and unlike it it needs the truth."""
    face = generic_regions()["face"]
    M = case.scene.world_matrix("Face")
    Y = case.scene.world_points("Face") + row["displacement"] @ M[:3, :3].T
    V, F = fit["true_surface"](case.motion, row["amplitude"])
    return float(np.median(point_to_surface(Y[face], V, F)[0]))


def ict_transfer_case(seed: int, ict: dict, amplitudes=None, *, key: str = "open_jaw", n_points: int = 120_000,
                      noise_mm: float = 0.2, capture_pose_deg: float = 10.0, texture: str | None = None):
    """CaptureCase: an ICT identity's motion (``key``: open_jaw or stretch_l_cornerlip, drawn
    as in :func:`ict_cases`) transferred onto a synthetic head of the generic topology (the
    generic head smoothly reshaped, as the hinge and lip families' heads).  The generic head
    is fitted to the identity's clean scan; each of its Face vertices takes the ICT
    displacement at its closest point on the identity (turned into the model frame; a lip
    vertex on its own lip, :mod:`helpers.lip_sides`), and that field moves the synthetic head.  Scanned as the other families' (neutral posed up to 3
    degrees, captures up to ``capture_pose_deg`` further, ``noise_mm`` along the rays)."""
    rng = np.random.default_rng([seed, 1717])
    motion = {"open_jaw": random_open_jaw, "stretch_l_cornerlip": random_smile_l}[key](rng)
    head = ict_identity(ict, rng, names=sorted({t[0] for t in motion.terms}))
    P, N, pose, _ = range_scan(head.V, head.F, n_points=n_points, noise_mm=0.0, pose_deg=(0.0, 0.0, 0.0), seed=seed)
    generic, fps = load_generic_head()
    fit = fit_neutral_to_scan(generic, fps, ScanCloud(P, N), face_mask=generic_regions()["face"])
    _, truth_for = _read_at_fit(head, fit, fit.scan_to_model @ pose, fps)
    scene, fps = reshaped_generic(rng)
    return family_case(seed, rng, scene, fps, motion, key, truth_for(motion), amplitudes or ICT_AMPLITUDES[key],
                       {"n_points": n_points, "noise_mm": noise_mm, "capture_pose_deg": capture_pose_deg,
                        "texture": texture})
