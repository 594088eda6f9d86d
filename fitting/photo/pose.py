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

__all__ = ["GridModel", "grid_model", "visible", "chain_samples", "initial_pose", "head_mesh"]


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


def chain_samples(V: np.ndarray, edges: np.ndarray, step_mm: float = 1.0):
    """Points every ~step_mm along the painted edges: (S, 3) float64 and, for each, the
    edge's two vertices (S, 2) int64 and its weight along the edge (S,) float64."""
    a, b = V[edges[:, 0]], V[edges[:, 1]]
    n = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step_mm)).astype(np.int64)
    e = np.repeat(np.arange(len(edges)), n)
    k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    t = (k + 0.5) / n[e]
    return a[e] + t[:, None] * (b[e] - a[e]), edges[e], t


def visible(camera, V: np.ndarray, F: np.ndarray, query: np.ndarray, normals: np.ndarray,
            min_cos: float = 0.15, tol_mm: float = 1.5) -> np.ndarray:
    """(Q,) bool: query points (Q, 3) on the mesh V (n, 3), F (f, 3) that face the camera
    (normals (Q, 3), cos > min_cos) and are the first surface hit from its centre."""
    import open3d as o3d

    d = camera.center - query
    dist = np.linalg.norm(d, axis=1)
    d = d / np.maximum(dist, 1e-9)[:, None]
    facing = (normals * d).sum(axis=1) > min_cos
    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(V.astype(np.float32), F.astype(np.uint32))
    rays = np.concatenate([np.repeat(camera.center[None], len(query), 0), -d], axis=1)
    hit = rs.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy()
    uv, _ = camera.project(query)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height - 1)
    return facing & (hit > dist - tol_mm) & inside


def _head_rotation(cams: dict) -> np.ndarray:
    """(3, 3) head axes -> board frame from the viewing directions of 'front' and 'side'."""
    z = -cams["front"].R[2]                 # the front camera looks along the head's -z
    x = -cams["side"].R[2]                  # the side camera (on +x) along -x
    y = np.cross(z, x)
    # image up is the head's up: keep y pointing against both cameras' image y
    if y @ (cams["front"].R[1] + cams["side"].R[1]) > 0:
        y = -y
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=1)


def _moments(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Centroid (2,) and RMS radius of image points (n, 2)."""
    c = p.mean(axis=0)
    return c, float(np.sqrt(((p - c) ** 2).sum(axis=1).mean()))


def initial_pose(cams: dict, skeletons: dict, V: np.ndarray, normals: np.ndarray, edges: np.ndarray,
                 occluder: tuple[np.ndarray, np.ndarray], iterations: int = 4, outline=None,
                 info: dict | None = None) -> np.ndarray:
    """(4, 4) similarity: generic head (model mm) -> board frame.

    cams {view: Camera}; skeletons {view: (H, W) bool painted centre lines}; V (n, 3),
    normals (n, 3) the generic Face; edges (G, 2) the painted edges; occluder (Vo (m, 3),
    Fo (f, 3)) the whole generic head (hair hides the scalp's grid); outline: optional
    ({view: photo_outline.Outline}, (n,) bool Face vertices that may meet it): when the grid's
    pose leaves the Face's contour off the outline (OUTLINE_REFIT_PX), the outline is fitted
    first (size, position and pitch: :func:`_outline_fit`) and kept in the chamfer fit.  The
    grid alone is periodic: a head whose size differs from the moments' guess (seed 6: placed
    8 % too small) locks onto lines one row or column off, and a face tilted against the
    generic one (seed 8: 7 degrees) is placed a row low; the outline has no such second
    minimum.  info: filled with the grid pose's outline offset (px), whether the outline
    refit ran, and 'alternatives': the other start poses (the outline's, one per
    OUTLINE_WEIGHTS not yet used) as functions of no arguments giving the (4, 4), for the
    caller to label and choose from when the first labels poorly
    (:func:`fitting.photo.starts.best_start`)."""
    from fitting.photo.pose_steps import (_chamfer, _head_placement, _match_moments, _outline_offset_px,
                                           _outline_starts, _paint_distances, _paint_moments)

    head = _head_placement(cams, V, normals, edges, occluder, outline)
    start = _match_moments(head, _paint_moments(skeletons), iterations)
    dts = _paint_distances(skeletons)
    s, Rm, T = _chamfer(head, dts, *start, 0.0)
    off = _outline_offset_px(head, s, Rm, T)
    refit = bool(off and off > OUTLINE_REFIT_PX)
    if info is not None:
        info.update({"grid_pose_outline_px_median": off, "outline_refit": refit})
    if off is None:
        return head.pose(s, Rm, T)
    # the pose from the outline: size, position and the head's pitch (see _outline_fit)
    starts = _outline_starts(head, dts, start, OUTLINE_WEIGHTS)
    if info is not None:
        # the other starts cost a chamfer fit each: computed only when asked for (a start
        # whose labels cover poorly: fitting.photo.starts.best_start)
        info["alternatives"] = starts[1:] if refit else starts
    # the grid fit is off the head's outline: start again from the outline, then the grid
    # and the outline together
    return starts[0]() if refit else head.pose(s, Rm, T)


def _outline_fit(cams, pairs, place, s, Rm, T, axis, rounds: int = 3):
    """(s, Rm (3, 3), T (3,)) refined from (s, Rm, T) so the Face's contour meets the
    photos' outlines: size, position and a turn about axis (3,) (the head's left-right
    axis: the pitch).  pairs(s, Rm, T, max_px) -> silhouette pairs (see _silhouette_pairs);
    place(points, s, Rm, T) -> board frame.  Yaw and roll stay the cameras' (a profile and
    a jaw are too little to turn the head by about the other axes); the pitch is the
    profile's own slope, which the grid's chamfer fit alone got wrong (seed 8: its face
    tilted 7 degrees against the generic head's, the pose ended 13 mm off)."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    for _ in range(rounds):
        sil = pairs(s, Rm, T, 60.0)
        if sil is None:
            break

        def turned(a):
            return Rotation.from_rotvec(a * axis).as_matrix() @ Rm

        p = least_squares(lambda p: _outline_residual(
            cams, sil, lambda q: place(q, s * np.exp(p[0]), turned(p[4]), T + p[1:4])), np.zeros(5),
            loss="soft_l1", f_scale=5.0, x_scale=np.array([0.02, 5.0, 5.0, 5.0, 0.02]), max_nfev=30).x
        s, T, Rm = s * np.exp(p[0]), T + p[1:4], turned(p[4])
    return s, Rm, T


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


def _silhouette_pairs(cams, outline, V, normals, occluder, place, R, max_px):
    """{view: (vertex idx (k,), normal n2 (k, 2), target px (k, 2), the vertices (k, 3) in
    V)}: the Face's contour vertices (V placed by place, normals turned by R (3, 3)) and
    where along n2 the photo's outline is; None when no view has 5."""
    from fitting.photo.outline import outline_matches

    outlines, allowed = outline
    X, N, occ = place(V), normals @ R.T, (place(occluder[0]), occluder[1])
    out = {}
    for v, cam in cams.items():
        i, uv, n2, off = outline_matches(cam, outlines[v], X, N, occ, allowed, max_px)
        ok = np.isfinite(off)
        if ok.sum() >= 5:
            out[v] = (i[ok], n2[ok], uv[ok] + off[ok, None] * n2[ok], V[i[ok]])
    return out or None


def _outline_residual(cams, sil, place):
    """(k,) px: the contour vertices' offsets along their normal from the outline points."""
    out = []
    for v, (i, n2, q, X) in sil.items():
        uv, _ = cams[v].project(place(X))
        out.append(((uv - q) * n2).sum(axis=1))
    return np.concatenate(out)


def _sample(img: np.ndarray, uv: np.ndarray, outside: float = 30.0) -> np.ndarray:
    """Bilinear samples (n,) of a float image (H, W) at pixels uv (n, 2); ``outside`` off it."""
    from scipy.ndimage import map_coordinates

    v = map_coordinates(img, [uv[:, 1], uv[:, 0]], order=1, mode="constant", cval=outside)
    return np.minimum(v, outside)


def head_mesh(scene) -> tuple[np.ndarray, np.ndarray]:
    """Every Shape of a Scene in world coordinates: V (m, 3) float64, F (f, 3) int64."""
    Vs, Fs, k = [], [], 0
    for shape, m in scene.shapes():
        g = shape.geometry
        Vs.append(g.points @ m[:3, :3].T + m[:3, 3])
        Fs.append(g.triangles() + k)
        k += len(g.points)
    return np.concatenate(Vs), np.concatenate(Fs).astype(np.int64)
