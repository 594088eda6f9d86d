#!/usr/bin/env python3
"""Write tests/data/generic_small.adt: a small hand-built ADT for the generic head.

    .venv/bin/python tests/data/make_generic_small_adt.py      (run once; the output is committed)

Vertices are picked by geometry (regions and feature points of ``headmodel.generic``):

- MIAP 3 open_jaw, borders 0 540 1080: Transform Jaw (LowerTeeth) rotates about +x through
  its centre (the hinge) at the angle rate ``direction: r`` (angle = r F MNS0/1024) that
  lowers the chin 2.1 by 540 MNS units at F = 540 (a rotation's drop per radian falls as the
  chin swings back: at 1080 it is 15 % short of 1080 units); a positive angle swings the
  chin down and back.  The chin / lower lip / under-chin Face vertices follow the same rotation with
  a weight (1 on the lower lip and chin, fading towards the upper lip, the jaw angles and
  down the neck), as a mesh table of the rotation's chords: the two intervals bend the path.
- MIAP 19 close_t_l_eyelid, borders 0 512 1024: the left upper-lid vertices (the 'eyelids'
  rings plus the margin in the socket, above the eye centre) rotate about x
  through the eyeball centre so that 3.1 drops by F IRISD units (1024 = on the lower lid
  3.3); the angle is weighted by a raised cosine across the eye's width (corners still) and
  fades with height above the lid margin.  Arc chords: nonlinear.
- MIAP 6 stretch_l_cornerlip, borders -300 0 300: vertices around the left lip corner move
  +x (and a little back) for F > 0, half as fast towards the middle (and a little forward)
  for F < 0 (more would push the lips into the teeth), with a raised-cosine weight over 0.6 MW0 around the corner.
- MIAP 23 yaw_l_eyeball: Transform LeftEyeY rotation about +y; a positive angle turns the
  gaze (+z) towards +x, the face's own left, which is MPEG-4's positive direction.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from headmodel.adt import ADT, MeshTable, ParameterTable, TransformTable, dumps  # noqa: E402
from headmodel.atomic import atomic_write_text  # noqa: E402
from headmodel.feature_points import fapu_from_points, feature_point_positions  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402

OUT = Path(__file__).resolve().parent / "generic_small.adt"
X = np.array([1.0, 0.0, 0.0])


def rotate(P: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """P (M, 3) rotated about the line (pivot, unit axis) by per-point angles (M,) (Rodrigues)."""
    v = P - pivot
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return pivot + v * c + np.cross(axis, v) * s + axis * (v @ axis)[:, None] * (1 - c)


def arc_displacements(P, pivot, axis, weights, angles_at_borders, borders, fapu):
    """(M, K, 3) per-interval displacements (per FAP unit, / FAPU) of points rotating by
    ``weights * angle(border)``: the chords between the positions at consecutive borders."""
    pos = np.stack([rotate(P, pivot, axis, weights * a) for a in angles_at_borders])
    steps = np.diff(np.asarray(borders, dtype=np.float64))
    return np.transpose(np.diff(pos, axis=0) / (steps[:, None, None] * fapu), (1, 0, 2))


def angle_for_drop(p, pivot, drops):
    """Angles (about +x through pivot) that lower point ``p`` by ``drops`` (mm)."""
    grid = np.linspace(0.0, 1.2, 4801)
    y = rotate(np.repeat(p[None], len(grid), 0), pivot, X, grid)[:, 1]
    fall = p[1] - y
    top = int(np.argmax(fall)) + 1                 # monotonic part of the arc
    return np.interp(drops, fall[:top], grid[:top])


def smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def raised_cosine(d, radius):
    return 0.5 * (1 + np.cos(np.pi * np.clip(d / radius, 0.0, 1.0)))


def jaw_tables(scene, fp, fapu, regions):
    borders = np.array([0, 540, 1080])
    mns = fapu["MNS0"] / 1024
    hinge = scene.node("Jaw").center
    # a constant-rate rotation lowers the chin less per radian as it swings back, so F MNS
    # units of drop holds at one amplitude only: the middle border, where speech lives
    rate = float(angle_for_drop(fp["2.1"], hinge, borders[1] * mns)) / (borders[1] * mns)
    angles = rate * borders * mns
    face = scene.node("Face").points
    mouth_y = (fp["2.2"][1] + fp["2.3"][1]) / 2
    jaw_z = (fp["2.13"][2] + fp["2.14"][2]) / 2
    w = (smoothstep((mouth_y - face[:, 1]) / 4.0)               # below the lip contact
         * smoothstep((face[:, 2] - jaw_z) / 25.0)              # in front of the jaw angles
         * smoothstep(1 - (fp["2.1"][1] - face[:, 1]) / 35.0))  # fading down the neck
    w[regions["scalp"] | regions["ears"]] = 0
    idx = np.flatnonzero(w > 1e-3)
    face_tab = MeshTable("Face", borders, idx,
                         arc_displacements(face[idx], hinge, X, w[idx], angles, borders, mns))
    jaw = TransformTable("Jaw", "rotation", [1, 0, 0, 0], direction=[round(rate, 6)])
    return ParameterTable(3, meshes=[face_tab], transforms=[jaw])


def eyelid_table(scene, fp, fapu, regions):
    borders = np.array([0, 512, 1024])
    irisd = fapu["IRISD0"] / 1024
    centre = scene.node("LeftEyeY").center
    angles = angle_for_drop(fp["3.1"], centre, borders * irisd)
    face = scene.node("Face").points
    eye = scene.node("LeftEye").points
    radius = np.linalg.norm(eye - centre, axis=1).max()
    # the lid margin itself lies in the socket, outside the 'eyelids' rings: add what hugs the eyeball
    socket = np.linalg.norm(face - centre, axis=1) < radius + 3.0
    upper = (regions["eyelids"] | socket) & (face[:, 0] > 0) & (face[:, 1] > centre[1])
    idx = np.flatnonzero(upper)
    P = face[idx]
    mid_x = (fp["3.7"][0] + fp["3.11"][0]) / 2
    half_w = abs(fp["3.7"][0] - fp["3.11"][0]) / 2
    height = (P[:, 1] - fp["3.1"][1]) / max(P[:, 1].max() - fp["3.1"][1], 1e-6)
    t = np.abs(P[:, 0] - mid_x) / half_w
    # the opening is roughly elliptical, so an elliptical weight closes the margin evenly
    w = np.sqrt(np.clip(1 - t * t, 0.0, 1.0)) * (1 - smoothstep(height))
    keep = w > 1e-3
    D = arc_displacements(P[keep], centre, X, w[keep], angles, borders, irisd)
    return ParameterTable(19, meshes=[MeshTable("Face", borders, idx[keep], D)])


def corner_table(scene, fp, fapu, regions):
    borders = np.array([-300, 0, 300])
    face = scene.node("Face").points
    corner = (fp["2.4"] + fp["8.3"]) / 2
    w = raised_cosine(np.linalg.norm(face - corner, axis=1), 0.6 * fapu["MW0"])
    w[(face[:, 0] < 0) | regions["scalp"] | regions["ears"]] = 0
    idx = np.flatnonzero(w > 1e-3)
    neg = np.array([-0.5, 0.0, 0.08])      # per unit of |F| for F < 0: inwards, half as far
    pos = np.array([1.0, 0.0, -0.25])      # F > 0: outwards, a little back round the teeth
    D = w[idx, None, None] * np.stack([neg, pos])[None]
    return ParameterTable(6, meshes=[MeshTable("Face", borders, idx, D)])


def build() -> ADT:
    scene, points = load_generic_head()
    fp = feature_point_positions(scene, points)
    fapu = fapu_from_points(fp)
    regions = generic_regions()
    tables = [jaw_tables(scene, fp, fapu, regions), corner_table(scene, fp, fapu, regions),
              eyelid_table(scene, fp, fapu, regions),
              ParameterTable(23, transforms=[TransformTable("LeftEyeY", "rotation", [0, 1, 0, 0])])]
    for t in tables:
        for m in t.meshes:       # 1e-5 mm per FAPU unit is far below what a render shows
            m.displacements = np.round(m.displacements, 5)
    return ADT({k: round(v, 4) for k, v in fapu.items()}, tables)


def main() -> int:
    adt = build()
    header, rest = dumps(adt).split("\n", 1)
    atomic_write_text(OUT, f"{header}\n# generated by tests/data/make_generic_small_adt.py; do not edit\n{rest}")
    for t in adt.tables:
        n = sum(len(m.vertices) for m in t.meshes)
        print(f"MIAP {t.fap:2d} {t.name:20s} {n:5d} vertices, {len(t.transforms)} transforms")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
