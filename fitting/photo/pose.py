"""The generic head's painted grid as a graph, what a camera sees of it, and where the head is.

The grid (the Face edges that carry paint, ``(G, 2)`` vertex pairs, defined on the generic
head's topology; ``synth.grid.grid_edges`` makes them) becomes a graph of **grid
nodes** (vertices where >= 3 painted edges meet) joined by **chains** of painted edges
through vertices of degree 2.  :func:`initial_pose` places the generic head in the board
frame: its rotation from the two cameras (the front camera looks along -z of the head, the
side camera along -x), its position and size from the moments of the painted centre lines
in both photos, then a chamfer fit of the projected grid to those lines; from the head's
outline instead (size, position, pitch) when that leaves the face off the outline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fitting.photo.pose_search import paint_points, search_start
from fitting.photo.pose_steps import (chamfer, head_placement, match_moments, outline_offset_px, outline_starts,
                                      paint_distances, paint_moments)

__all__ = ["GridModel", "grid_model", "initial_pose", "head_mesh"]


@dataclass
class GridModel:
    """nodes (N,) int64 Face vertices; adj (A, 2) int64 node-index pairs joined by a chain;
    chains: list of (k,) int64 vertex paths, one per adj row (node to node, ends included);
    edges (G, 2) int64 the painted Face edges."""

    nodes: np.ndarray
    adj: np.ndarray
    chains: list
    edges: np.ndarray


def grid_model(edges: np.ndarray, n_points: int) -> GridModel:
    """The grid graph of painted Face edges (G, 2) int64 over n_points vertices."""
    e = np.unique(np.sort(np.asarray(edges, dtype=np.int64), axis=1), axis=0)
    deg = np.bincount(e.ravel(), minlength=n_points)
    nodes = np.flatnonzero(deg >= 3)
    nbr: dict[int, list[int]] = {}
    for a, b in e.tolist():
        nbr.setdefault(a, []).append(b)
        nbr.setdefault(b, []).append(a)
    index = {int(v): i for i, v in enumerate(nodes)}
    adj, chains, seen = [], [], set()
    for v in nodes.tolist():
        for w in nbr[v]:
            path, prev, cur = [v, w], v, w
            while cur not in index and deg[cur] == 2:
                nxt = [x for x in nbr[cur] if x != prev][0]
                prev, cur = cur, nxt
                path.append(cur)
            if cur not in index or cur == v:
                continue
            key = (min(v, cur), max(v, cur), min(path[1], path[-2]))
            if key in seen:
                continue
            seen.add(key)
            adj.append((index[v], index[cur]))
            chains.append(np.array(path, dtype=np.int64))
    return GridModel(nodes, np.array(adj, dtype=np.int64).reshape(-1, 2), chains, e)


def initial_pose(cams: dict, skeletons: dict, V: np.ndarray, normals: np.ndarray, edges: np.ndarray,
                 occluder: tuple[np.ndarray, np.ndarray], iterations: int = 4, outline=None,
                 info: dict | None = None) -> np.ndarray:
    """(4, 4) similarity: generic head (model mm) -> board frame.

    cams {view: Camera}; skeletons {view: (H, W) bool painted centre lines}; V (n, 3),
    normals (n, 3) the generic Face; edges (G, 2) the painted edges; occluder (Vo (m, 3),
    Fo (f, 3)) the whole generic head (hair hides the scalp's grid); outline: optional
    ({view: photo_outline.Outline}, (n,) bool Face vertices that may meet it): when the grid's
    pose leaves the Face's contour off the outline (OUTLINE_REFIT_PX), the outline is fitted
    first (size, position and pitch: :func:`outline_fit`) and kept in the chamfer fit.  The
    grid alone is periodic: a head whose size differs from the moments' guess (seed 6: placed
    8 % too small) locks onto lines one row or column off, and a face tilted against the
    generic one (seed 8: 7 degrees) is placed a row low; the outline has no such second
    minimum.  info: filled with the grid pose's outline offset (px), whether the outline
    refit ran, and 'alternatives': the other start poses (the outline's, one per
    OUTLINE_WEIGHTS not yet used) as functions of no arguments giving the (4, 4), for the
    caller to label and choose from when the first labels poorly
    (:func:`fitting.photo.starts.best_start`)."""
    head = head_placement(cams, V, normals, edges, occluder, outline)
    start = match_moments(head, paint_moments(skeletons), iterations)
    dts = paint_distances(skeletons)
    start = search_start(head, dts, paint_points(skeletons), start, info)
    s, Rm, T = chamfer(head, dts, *start, 0.0)
    off = outline_offset_px(head, s, Rm, T)
    refit = bool(off and off > OUTLINE_REFIT_PX)
    if info is not None:
        info.update({"grid_pose_outline_px_median": off, "outline_refit": refit})
    if off is None:
        return head.pose(s, Rm, T)
    # the pose from the outline: size, position and the head's pitch (see outline_fit)
    starts = outline_starts(head, dts, start, OUTLINE_WEIGHTS)
    if info is not None:
        # the other starts cost a chamfer fit each: computed only when asked for (a start
        # whose labels cover poorly: fitting.photo.starts.best_start)
        info["alternatives"] = starts[1:] if refit else starts
    # the grid fit is off the head's outline: start again from the outline, then the grid
    # and the outline together
    return starts[0]() if refit else head.pose(s, Rm, T)


OUTLINE_WEIGHTS = (3.0, 6.0, 10.0)
"""Weights of an outline point against a grid sample in the initial pose's chamfer fit, one
start pose each from the outline's pose (the first of them the start when the outline refit
runs; all of them the fallbacks of a grid start that labels poorly).  Which weight lands on the right grid columns
is not smooth in the weight (seed 6 without fit_photos' outline-only pre-deformation: 6 and
10 right, 3, 8 and 15 a cheek one column off; with it: 3, 6, 10 give front labels 0.959,
0.953, 0.957), so fit_photos labels from the first and, only when its labels cover poorly,
from the others, keeping the start whose labels take up most junctions
(:func:`fitting.photo.starts.best_start`)."""

OUTLINE_REFIT_PX = 8.0
"""The grid's chamfer pose is redone from the outline when the Face's contour lies farther
than this (median over both views, px) from the photos' outlines: seeds 1-5 lie 2-5 px off
(jaws differ), seed 6, placed 8 % too small, 17 px."""


def head_mesh(scene) -> tuple[np.ndarray, np.ndarray]:
    """Every Shape of a Scene in world coordinates: V (m, 3) float64, F (f, 3) int64."""
    Vs, Fs, k = [], [], 0
    for shape, m in scene.shapes():
        g = shape.geometry
        Vs.append(g.points @ m[:3, :3].T + m[:3, 3])
        Fs.append(g.triangles() + k)
        k += len(g.points)
    return np.concatenate(Vs), np.concatenate(Fs).astype(np.int64)
