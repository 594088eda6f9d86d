"""A search for the generic head's start pose on a two-sided chamfer of the grid.

The moments of the painted lines (``pose_steps.match_moments``) place the head where the
paint's centre is, and that centre moves with whatever hides paint that the generic head
does not hide (a collar over the neck, hair cut another way, an ear that shows its folds):
on photos of another renderer's person (issue 18) the start lay 27 mm off at the nose tip
(30 mm in depth, 15 sideways), where the one-sided chamfer (model samples to the nearest
paint) then locks onto lines a row or column off, or shrinks the head into the dense paint.
A two-sided cost also asks every painted pixel to have a model line near it, so neither a
shift nor a shrink is free; truncated at TRUNCATE_PX, so paint off the head (a patterned
shirt) and model lines the photo cannot show cost a constant and pull nowhere.  Around the
right pose it falls steadily from 30 mm off along every axis and has a sharp minimum, so a
compass search from the moments' start finds it (there: 9.7 mm at the nose tip, 2.1 mm face
median, in 135 evaluations, 2.5 s); ``pose_steps.chamfer`` then refines it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from fitting.photo.projection import sample_image

__all__ = ["search_start", "paint_points", "two_sided_cost", "STEPS", "MIN_STEPS"]

TRUNCATE_PX = 8.0
"""Distances in the two-sided cost are cut here: about half a grid spacing on a face 300-400
px wide (every second loop, ~10 mm apart), so a line a row off costs as much as none."""

STEPS = (8.0, 8.0, 8.0, 4.0, 4.0, 0.04)
"""First steps of the compass search: shifts (mm), pitch and yaw (deg), log size: a third of
the 30 mm funnel the cost shows around the right pose."""

MIN_STEPS = (0.7, 0.7, 0.7, 0.4, 0.4, 0.004)
"""The search stops when every step is under these: below what the labels reach (a few px)."""

MAX_EVALS = 400
"""A bound on the cost's evaluations (~20 ms each): seed 0 of the second renderer took 135."""

_MAX_PAINT = 2500


def paint_points(skeletons: dict, rng_seed: int = 0) -> dict:
    """{view: (P, 2) float64} up to _MAX_PAINT pixels of each view's painted centre lines
    (H, W) bool, drawn evenly (a fixed seed: the same photos give the same pose)."""
    rng = np.random.default_rng(rng_seed)
    out = {}
    for v, sk in skeletons.items():
        p = np.stack(np.nonzero(sk)[::-1], axis=1).astype(np.float64)
        out[v] = p[rng.permutation(len(p))[:_MAX_PAINT]] if len(p) > _MAX_PAINT else p
    return out


def two_sided_cost(head, dts: dict, paint: dict, vis: dict, s, Rm, T) -> float:
    """Mean truncated px from the grid samples seen (vis {view: (S,) bool}) at (s, Rm, T) to
    the paint (distance images dts) plus from the paint pixels (paint {view: (P, 2)}) to
    the projected samples, summed over the views."""
    X = head.place(head.samples, s, Rm, T)
    total = 0.0
    for v, cam in head.cams.items():
        uv, depth = cam.project(X[vis[v]])
        uv = uv[depth > 0]
        if len(uv) < 3 or len(paint[v]) == 0:
            total += 2 * TRUNCATE_PX
            continue
        total += float(np.minimum(sample_image(dts[v], uv), TRUNCATE_PX).mean())
        back = cKDTree(uv, balanced_tree=False, compact_nodes=False).query(paint[v])[0]
        total += float(np.minimum(back, TRUNCATE_PX).mean())
    return total


def _turn(axis: np.ndarray, deg: float) -> np.ndarray:
    return Rotation.from_rotvec(np.radians(deg) * axis).as_matrix()


def _pose_at(head, start, p):
    """(s, Rm, T) of the search's parameters p (6,): shifts along the start's head axes (mm),
    pitch and yaw (deg), log size."""
    s0, Rm0, T0 = start
    axes = Rm0 @ head.R0
    Rm = _turn(axes[:, 1], p[4]) @ _turn(axes[:, 0], p[3]) @ Rm0
    return s0 * np.exp(p[5]), Rm, T0 + axes @ p[:3]


def _seen(head, pose) -> dict:
    X = head.place(head.samples, *pose)
    Nx = head.sample_normals @ (pose[1] @ head.R0).T
    return {v: head.seen(cam, X, Nx, *pose) for v, cam in head.cams.items()}


def search_start(head, dts: dict, paint: dict, start, info: dict | None = None):
    """(s, Rm, T): a compass search from ``start`` (s, Rm, T) (the moments' pose) on the
    two-sided cost: each parameter (three shifts, pitch, yaw, size) stepped both ways, a
    step that lowers the cost taken, the steps halved when none does (STEPS to MIN_STEPS).
    On the second renderer's photos the cost falls steadily towards the right pose from 30
    mm off along every axis, with its minimum sharp within a few mm (docs/photo_study.md,
    "Another renderer"), so a descent gets there where a one-sided chamfer does not.
    head: pose_steps' head placement; dts {view: distance image}; paint {view: (P, 2)}.
    info: gets the start's and the result's costs and the evaluations."""
    p = np.zeros(6)
    step = np.array(STEPS, dtype=np.float64)
    vis = _seen(head, start)
    best = c0 = two_sided_cost(head, dts, paint, vis, *start)
    evals = 1
    while (step > MIN_STEPS).any() and evals < MAX_EVALS:
        moved = False
        for k in np.flatnonzero(step > MIN_STEPS):
            for sign in (1.0, -1.0):
                q = p.copy()
                q[k] += sign * step[k]
                c = two_sided_cost(head, dts, paint, vis, *_pose_at(head, start, q))
                evals += 1
                if c < best - 1e-9:
                    best, p, moved = c, q, True
                    if k in (3, 4):
                        vis = _seen(head, _pose_at(head, start, p))
                    break
        if not moved:
            step = step / 2
    if info is not None:
        info.update({"search_cost_start": c0, "search_cost": best, "search_evaluations": evals,
                     "search_shift_mm": p[:3].tolist(), "search_turn_deg": p[3:5].tolist(),
                     "search_size": float(np.exp(p[5]))})
    return _pose_at(head, start, p)
