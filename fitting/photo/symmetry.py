"""The face's mirror image as a weak prior on what only one photo sees.

A front and a side photo triangulate the near half of the face (the half the side camera
sees) and the centre line; the far half is seen by the front camera alone, so its grid nodes
constrain only across their rays and their depth is the deformation's guess.  That half is
where the photo fit's largest errors were (seeds 10 and 11: the face's 95th percentile 2.8
mm, from vertices on the far cheek and eye 3.6-4 mm off in depth; docs/photo_study.md,
"Mirror prior").  A face is nearly symmetric, so the far node's depth along its ray is pulled,
weakly, towards the mirror image of its triangulated twin: the person's own near half,
reflected in their own symmetry plane (through the triangulated centre-line nodes).
"""

from __future__ import annotations

import numpy as np

from fitting.rigid import reflection_matrix, transform_points
from headmodel.generic_build.anatomy import mirror_map

__all__ = ["MIRROR_WEIGHT", "mirror_nodes", "symmetry_plane", "mirror_targets"]

MIRROR_WEIGHT = 0.25
"""The photo fit's default weight of a far node's mirrored depth (against a triangulated
node's 1; fitting.photo.fit_photos.PhotoFitOptions.mirror_weight; 0 leaves the prior out).
The far half's depth has to come from somewhere: the generic head's, or the person's own near
half.  Given each person's grid exactly (bench/photo_far_half_study.py, docs/photo_study.md
"The far half's depth"), the generic head's depth leaves the face's 95th percentile at
1.6-9.6 mm on 24 ICT-FaceKit identities and 6.8 mm on the real scan of
``real-scans/lee_perry_smith_head.obj``, the mirror's at 0.9-1.5 mm on all 25 (on the
project's synthetic people, made from the generic head so its depth is right for them by
construction, 0.9-3.4 against 0.8-2.7 mm, lower on 9 of 14).  On the second renderer's
photos (bench/photo_foreign_study.py) it took the fitted pairs from 0.69-1.10 mm median and
3.1-5.4 mm p95 to 0.51-0.90 and 2.2-4.2.  The weight itself matters little (seed 0's labels
deformed again with 0.25 and with 1: the face 0.87 / 3.00 and 0.86 / 3.01 mm); 0.25 keeps a
mirrored depth from outweighing a node that is triangulated."""

MAX_ACROSS_MM = 3.0
"""Farthest (mm) a twin's reflection may pass from the ray of a node seen by one photo for
the pair to be used: beyond the 1-3 mm by which faces differ from their mirror image."""

MIRROR_TOL_MM = 1.0
"""Largest distance (mm) between a node reflected in the generic head's x = 0 plane and its
twin: the generic head is MakeHuman's symmetric mesh, its twins lie within 1e-3 mm."""


def mirror_nodes(V0: np.ndarray, nodes: np.ndarray, *, tol_mm: float = MIRROR_TOL_MM) -> np.ndarray:
    """(N,) int64: for each grid node (``nodes`` (N,) int64 vertices of the generic Face V0
    (n, 3) mm, x = 0 its symmetry plane) the index into ``nodes`` of its mirror twin, itself
    for a node on the centre line, -1 where none lies within tol_mm."""
    return mirror_map(np.asarray(V0, np.float64)[np.asarray(nodes, np.int64)], tol=tol_mm)


def _reflect(X: np.ndarray, n: np.ndarray, off: float) -> np.ndarray:
    return transform_points(reflection_matrix(n, off * n), X)


def _across(d: np.ndarray, ray: np.ndarray) -> np.ndarray:
    return d - (d * ray).sum(axis=1, keepdims=True) * ray


def symmetry_plane(near: np.ndarray, far_points: np.ndarray, far_rays: np.ndarray, mid_points: np.ndarray,
                   normal_guess: np.ndarray) -> tuple[np.ndarray, float] | None:
    """(unit normal (3,), offset mm) of the face's symmetry plane n . x = offset.

    near (K, 3) mm triangulated nodes whose twins were seen by one photo only, through
    far_points (K, 3) along the unit far_rays (K, 3); mid_points (M, 3) points on the rays of
    centre-line nodes.  The plane is the one whose reflection of each near node lands on its
    twin's ray (and which holds the centre line): the reflections' offsets across the rays
    grow with the nodes' depth as the plane turns, so the turn is fixed to a fraction of a
    degree, where the placed generic head's x axis (normal_guess (3,)) is only as good as the
    start pose.  Robust (soft L1 at 1 mm): a mislabelled or asymmetric pair weighs less.
    None with fewer than 6 pairs."""
    from scipy.optimize import least_squares

    if len(near) < 6:
        return None
    n0 = np.asarray(normal_guess, np.float64) / np.linalg.norm(normal_guess)
    u = np.cross(n0, [0.0, 1.0, 0.0] if abs(n0[1]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(n0, u)
    centre = np.vstack([near, far_points, mid_points]).mean(axis=0)

    def plane(p):
        n = n0 + p[0] * u + p[1] * w
        n /= np.linalg.norm(n)
        return n, float(n @ centre) + p[2]

    def residual(p):
        n, off = plane(p)
        r = _across(_reflect(near, n, off) - far_points, far_rays).ravel()
        return np.concatenate([r, mid_points @ n - off])

    fit = least_squares(residual, np.zeros(3), loss="soft_l1", f_scale=1.0)
    return plane(fit.x)


def mirror_targets(idx: np.ndarray, tgt: np.ndarray, ray: np.ndarray, twin: np.ndarray,
                   normal_guess: np.ndarray, *, max_across_mm: float = MAX_ACROSS_MM) -> tuple[np.ndarray, np.ndarray]:
    """Depth targets for single-view nodes from their triangulated twins.

    idx (K,) int64 node indices, tgt (K, 3) mm, ray (K, 3) unit (zero for a triangulated
    node): ``triangulate.node_constraints``'s constraints; twin (N,) from
    :func:`mirror_nodes`; normal_guess (3,) the placed generic head's x axis.  returns node
    indices (k,) and targets (k, 3): for each single-view node whose twin is triangulated,
    the point on its ray nearest the twin's reflection in the face's symmetry plane
    (:func:`symmetry_plane`), where that reflection passes within max_across_mm of the ray
    (farther, the pair is not symmetric or not labelled alike); none when the plane is not
    fixed."""
    idx = np.asarray(idx, np.int64)
    tgt, ray = np.asarray(tgt, np.float64), np.asarray(ray, np.float64)
    tri = ~np.abs(ray).sum(axis=1).astype(bool)
    where = {int(k): i for i, k in enumerate(idx)}
    pairs = [(i, where[int(twin[k])]) for i, k in enumerate(idx.tolist())
             if not tri[i] and twin[k] >= 0 and twin[k] != k and tri[where.get(int(twin[k]), i)]]
    mid = [i for i, k in enumerate(idx.tolist()) if twin[k] == k]
    if not pairs:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    far, near = np.array(pairs).T
    plane = symmetry_plane(tgt[near], tgt[far], ray[far], tgt[mid], normal_guess)
    if plane is None:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    x = _reflect(tgt[near], *plane)
    off = np.linalg.norm(_across(x - tgt[far], ray[far]), axis=1)
    keep = off <= max_across_mm
    far, x = far[keep], x[keep]
    t = tgt[far] + ((x - tgt[far]) * ray[far]).sum(axis=1, keepdims=True) * ray[far]
    return idx[far], t
