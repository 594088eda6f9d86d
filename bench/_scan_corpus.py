"""The scan conventions study's subjects (issue 16): who is scanned, and what they wear.

A subject is a truth surface (the skin the fit is judged against) plus, for the subjects
built on the generic head's topology (synthetic heads and busts), things worn over it that a
scanner sees but the fit must not follow: the generic head's Hair mesh (a cap ~6 mm off the
scalp), a fuller hair shell (15 mm, a fringe over the top of the forehead), a knitted cap
(5 mm, its rim above the brows) and, on busts, a shirt over the shoulders and chest with a
collar around the neck.  Worn meshes are built in the generic head's frame and then moved by
the subject's own deformation, so they sit on that person's head.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CORPORA = Path(os.environ.get("HEADFORGE_CORPORA", ROOT / "no-corpora"))

__all__ = ["Subject", "synthetic_subjects", "ict_subjects", "bust_subjects", "HEADWEAR", "dress"]

HEADWEAR = ("none", "hair", "hair shell", "cap")
# the generic head's hairline and cap rim: heights (mm, generic frame, y up) at the front of the
# head (z >= 110), falling towards the nape by the slope per mm of depth.  The face region
# (headmodel.generic_regions 'face') reaches y 105 on the forehead, so the hair shell's fringe
# hides its top ~20 mm and the cap's rim its top ~10 mm, as a fringe or a beanie does.
HAIRLINE = (85.0, 0.6)
CAP_RIM = (95.0, 0.35)
HAIR_SHELL_MM, HAIR_RAMP_MM, CAP_MM, SHIRT_MM, COLLAR_MM = 15.0, 25.0, 5.0, 8.0, 10.0


@dataclass
class Subject:
    """V (n, 3) mm, F (m, 3): the truth surface in the generic head's frame; kind: synth / ict /
    bust; deform: the subject's deformation of generic-frame points (None: not generic-based);
    n_face: the leading vertices of V that are the generic Face (the rest, a bust's body)."""

    name: str
    kind: str
    V: np.ndarray
    F: np.ndarray
    deform: object = None
    n_face: int = 0


def _generic_face():
    from headmodel.generic import load_generic_head

    scene, _ = load_generic_head()
    return scene, scene.world_points("Face"), scene.node("Face").triangles()


def synthetic_subjects(n, *, first: int = 0, kind: str = "synth"):
    """The generic head smoothly deformed (tests/helpers/fit_subjects's recipe), seeds first.."""
    from _synthetic_scan import smooth_deformation

    _, V0, F = _generic_face()
    for k in range(first, first + n):
        def deform(P, k=k, c=V0.mean(axis=0)):
            return smooth_deformation(P, seed=k, amplitude_mm=3.0, centre=c)
        yield Subject(f"{kind}{k:02d}", kind, deform(V0), F, deform, len(V0))


def ict_subjects(n):
    """ICT-FaceKit identities (CORPORA/ict-facekit: the neutral plus identity mode k at +-2 sigma)."""
    if not (CORPORA / "ict-facekit" / "ict_skin.npz").is_file():
        print(f"no {CORPORA / 'ict-facekit'}: the ICT-FaceKit identities are left out", file=sys.stderr)
        return
    data = np.load(CORPORA / "ict-facekit" / "ict_skin.npz")
    V0 = data["neutral"].astype(float) * 10.0
    Q = data["polygons"]
    tri = np.vstack([Q[:, [0, 1, 2]], Q[Q[:, 3] >= 0][:, [0, 2, 3]]]).astype(np.int64)
    for k in range(n):
        sign = 2.0 if k % 2 == 0 else -2.0
        yield Subject(f"ict{k:02d}", "ict", V0 + sign * data["identity_modes"][k].astype(float) * 10.0, tri)


def body_below_the_head():
    """(V (n, 3) mm, F (m, 3)): MakeHuman's body (the vendored CC0 base mesh) below the generic
    head's neck cut, in the generic head's frame, down to mid-chest and without the arms: a bust."""
    from headmodel.generic_build.head_cut import cut_head, neck_loop
    from headmodel.generic_build.mhobj import joint_position, read_base_obj
    from headmodel.resources import makehuman_dir

    base = read_base_obj(makehuman_dir() / "3dobjs" / "base.obj")
    V = 100.0 * (base.vertices - joint_position(base, "head"))   # dm -> mm, 7.1 at the origin
    body = np.setdiff1d(base.group_faces("body"), cut_head(base, neck_loop(base)))
    Q = base.faces[body]
    keep = (V[Q][:, :, 1].min(axis=1) > -300.0) & (np.abs(V[Q][:, :, 0]).max(axis=1) < 230.0)
    Q = Q[keep]
    T = np.vstack([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])
    used, T = np.unique(T, return_inverse=True)
    return V[used], T.reshape(-1, 3).astype(np.int64)


def bust_subjects(n):
    """The generic head's Face on MakeHuman's shoulders and chest, deformed together (seeds
    100.., other people than the synthetic heads)."""
    from _synthetic_scan import smooth_deformation

    _, Vf, Ff = _generic_face()
    Vb, Fb = body_below_the_head()
    V0, F = np.vstack([Vf, Vb]), np.vstack([Ff, Fb + len(Vf)])
    for k in range(n):
        def deform(P, k=k, c=V0.mean(axis=0)):
            return smooth_deformation(P, seed=100 + k, amplitude_mm=3.0, centre=c)
        yield Subject(f"bust{k:02d}", "bust", deform(V0), F, deform, len(Vf))


def _outward_normals(V, F):
    from headmodel.geometry import vertex_normals

    N = vertex_normals(V, F)
    # MakeHuman's and the generic head's windings are outward, but a worn shell must not
    # depend on that: the normals that point away from the mesh's centre win
    return N if np.einsum("ij,ij->", N, V - V.mean(axis=0)) >= 0 else -N


def _above(V, line):
    """(n,) mm above a line (height at the front, slope per mm of depth behind z 110)."""
    front, slope = line
    return V[:, 1] - (front - slope * np.clip(110.0 - V[:, 2], 0.0, None))


def _shell(V, F, N, offset_mm):
    """The triangles of F whose corners all have offset > 0, moved out along N by offset (n,)."""
    tri = F[(offset_mm[F] > 0).all(axis=1)]
    used, T = np.unique(tri, return_inverse=True)
    return V[used] + N[used] * offset_mm[used, None], T.reshape(-1, 3).astype(np.int64)


def hair_shell(V, F, N):
    """A 15 mm shell of hair above the hairline, ramping up over 25 mm (no step at the hairline)."""
    h = _above(V, HAIRLINE)
    return _shell(V, F, N, np.where(h > 0, HAIR_SHELL_MM * np.clip(h / HAIR_RAMP_MM, 0.05, 1.0), 0.0))


def cap(V, F, N):
    """A knitted cap: a 5 mm shell above its rim, with the rim's step left as it is."""
    return _shell(V, F, N, np.where(_above(V, CAP_RIM) > 0, CAP_MM, 0.0))


def shirt(Vf, Vb, Fb):
    """A shirt over a bust's body (8 mm out, below the neck's base) and a collar: an elliptic
    tube 10 mm around the neck at its base.  Vf: the generic Face, Vb, Fb: the body."""
    body, T = _shell(Vb, Fb, _outward_normals(Vb, Fb), np.where(Vb[:, 1] < -135.0, SHIRT_MM, 0.0))
    neck = Vf[(Vf[:, 1] > -120.0) & (Vf[:, 1] < -100.0)]
    c = 0.5 * (neck.min(axis=0) + neck.max(axis=0))
    a, b = 0.5 * np.ptp(neck[:, 0]) + COLLAR_MM, 0.5 * np.ptp(neck[:, 2]) + COLLAR_MM
    m, rings = 48, np.linspace(-150.0, -105.0, 8)
    phi = 2 * np.pi * np.arange(m) / m
    ring = np.c_[c[0] + a * np.cos(phi), np.zeros(m), c[2] + b * np.sin(phi)]
    P = np.vstack([ring + [0.0, y, 0.0] for y in rings])
    i, j = np.meshgrid(np.arange(len(rings) - 1), np.arange(m), indexing="ij")
    p, q = (i * m + j).ravel(), (i * m + (j + 1) % m).ravel()
    tube = np.r_[np.c_[p, q, p + m], np.c_[q, q + m, p + m]]
    return np.vstack([body, P]), np.vstack([T, tube + len(body)])


def dress(subject: Subject, headwear: str, clothing: bool):
    """(V, F) of what the scanner sees: the subject's surface plus what it wears (both in the
    subject's frame); ICT subjects wear nothing (their topology has no known scalp)."""
    if subject.deform is None or (headwear == "none" and not clothing):
        return subject.V, subject.F
    scene, Vg, Fg = _generic_face()
    parts = [(subject.V, subject.F)]
    Ng = _outward_normals(Vg, Fg)
    if headwear == "hair":
        parts.append((scene.world_points("Hair"), scene.node("Hair").triangles()))
    elif headwear == "hair shell":
        parts.append(hair_shell(Vg, Fg, Ng))
    elif headwear == "cap":
        parts.append(cap(Vg, Fg, Ng))
    if clothing and subject.kind == "bust":
        Vb, Fb = body_below_the_head()
        parts.append(shirt(Vg, Vb, Fb))
    V, F, n = [parts[0][0]], [parts[0][1]], len(parts[0][0])
    for P, T in parts[1:]:
        V.append(subject.deform(P))
        F.append(T + n)
        n += len(P)
    return np.vstack(V), np.vstack(F)
