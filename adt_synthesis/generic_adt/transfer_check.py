#!/usr/bin/env python3
"""How well do generic tables transfer to a fitted head?  (a) versus (c), measured.

    .venv/bin/python adt_synthesis/generic_adt/transfer_check.py [--seeds 0 1 2]

For synthetic subjects (headmodel.makehuman.identity) the ground-truth motions of
headmodel.makehuman.expressions are made twice: on the generic head itself (what a perfect
generic table holds) and on the subject (the truth).  The generic motion is transferred:

- (a) same vertex indices, displacement times the ratio of the FAP's FAPU (subject/generic):
      copying FAPU-unit tables verbatim;
- (c) the same, each displacement rotated from the generic's local surface frame
      (vertex normal, first edge) into the subject's.

Error: RMS over the Face vertices that move > 0.1 mm in truth of |transferred - truth|,
relative to the RMS truth motion, at both capture-range ends of each FAP the synth covers.
Isolates the transfer: both sides use the same motion definitions.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from headmodel.faps import fap_by_number, fap_number
from headmodel.geometry import vertex_normals
from headmodel.makehuman.assets import base_vertices, joint_cubes
from headmodel.makehuman.deform import center_world, world_meshes
from headmodel.makehuman.expressions import MOTION_TABLE, build_expressions, capture_range, trajectory_points
from headmodel.makehuman.generic import load_generic
from headmodel.makehuman.identity import make_identity

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

__all__ = ["generic_info", "local_frames", "transfer_errors"]


def generic_info(g) -> dict:
    """The identity ``info`` of the generic head itself (scale 1, its own joints)."""

    W = world_meshes(g.scene)
    root = str(g.makehuman_root)
    B, M = base_vertices(root), g.makehuman_to_model
    joints = {k: (M[:3, :3] @ B[v].mean(axis=0) + M[:3, 3]).tolist() for k, v in joint_cubes(root).items()}
    eyes = {e: center_world(g.scene, g.eye_pivots[e][0]).tolist() for e in g.eye_meshes}
    return {"scale": [1.0, 1.0, 1.0], "origin": np.mean([W[e].mean(axis=0) for e in g.eye_meshes], axis=0).tolist(),
            "joints": joints, "eye_centers": eyes}


def local_frames(P: np.ndarray, tris: np.ndarray, first_nb: np.ndarray) -> np.ndarray:
    """(V, 3, 3) rows normal, tangent (towards the first neighbour), binormal; P (V, 3)."""

    n = vertex_normals(P, tris)
    t = P[first_nb] - P
    t -= (t * n).sum(axis=1, keepdims=True) * n
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    return np.stack([n, t, np.cross(n, t)], axis=1)


def transfer_errors(seed: int, names) -> list[tuple]:
    """[(name, amplitude, rel RMS error (a), rel RMS error (c), RMS truth mm)] for one subject."""
    import scipy.sparse as sp

    g = load_generic()
    subject, info = make_identity(np.random.default_rng(seed), g)
    mg = build_expressions(g.scene, g, generic_info(g), names=names)
    ms = build_expressions(subject, g, info, names=names)
    face = g.face
    tris = g.scene.node(face).triangles()
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    A = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(mg.world0[face]),) * 2).tocsr()
    A = (A + A.T).tocsr()
    first = A.indices[A.indptr[:-1]]
    Fg, Fs = local_frames(mg.world0[face], tris, first), local_frames(ms.world0[face], tris, first)
    R = np.einsum("vji,vjk->vik", Fs, Fg)                # generic frame -> subject frame
    out = []
    for name in names:
        fap = fap_by_number(fap_number(name))
        ratio = ms.fapu[fap.fapu] / mg.fapu[fap.fapu] if fap.fapu else 1.0
        for a in capture_range(name):
            if a == 0:
                continue
            try:
                dg = trajectory_points(mg, name, a)[face] - mg.world0[face]
                ds = trajectory_points(ms, name, a)[face] - ms.world0[face]
            except ValueError:           # the synth's jaw cannot reach 1080 on every subject
                continue
            moving = np.linalg.norm(ds, axis=1) > 0.1
            if moving.sum() < 5:
                continue
            ta, tc = ratio * dg, ratio * np.einsum("vij,vj->vi", R, dg)
            rms = lambda d: float(np.sqrt((np.linalg.norm(d[moving], axis=1) ** 2).mean()))  # noqa: E731
            out.append((name, a, rms(ta - ds) / rms(ds), rms(tc - ds) / rms(ds), rms(ds)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    a = ap.parse_args(argv)

    names = [n for n, spec in MOTION_TABLE.items() if spec[0] != "eyeball"]
    rows = [r for s in a.seeds for r in transfer_errors(s, names)]
    print(f"{'FAP':22s} {'ampl':>7s} {'(a) rel':>8s} {'(c) rel':>8s} {'truth mm':>9s}   (mean over seeds {a.seeds})")
    for name in names:
        for amp in sorted({r[1] for r in rows if r[0] == name}):
            rs = np.array([r[2:] for r in rows if r[0] == name and r[1] == amp])
            print(f"{name:22s} {amp:7.0f} {rs[:, 0].mean():8.3f} {rs[:, 1].mean():8.3f} {rs[:, 2].mean():9.2f}")
    allr = np.array([r[2:] for r in rows])
    print(f"{'all (median)':22s} {'':7s} {np.median(allr[:, 0]):8.3f} {np.median(allr[:, 1]):8.3f}")
    print(f"{'all (mean)':22s} {'':7s} {allr[:, 0].mean():8.3f} {allr[:, 1].mean():8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
