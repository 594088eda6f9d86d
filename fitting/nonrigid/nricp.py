"""Optimal-step non-rigid ICP (Amberg, Romdhani and Vetter, CVPR 2007) on scipy.sparse.

Every control node j carries an affine X_j (4, 3); a template vertex moves to
sum_j W_ij [v_i 1] X_j.  On a small template the nodes are the vertices and W = I, which is
Amberg's method exactly.  On a large one (a 15k-vertex skin) the unknowns live on ~2-3k
nodes (embedded deformation, Sumner et al. 2007): W blends each vertex's nearest nodes, so
every vertex still has a data term while each solve stays a small sparse factorisation.

Energy per step, for a stiffness alpha (decreasing over the schedule):
    alpha^2 |(M kron G) X|^2  +  |W_d (D X - U)|^2  +  beta^2 |D_l X - L|^2
with M the node-arc incidence matrix of the node graph, G = diag(1, 1, 1, gamma), U the
closest scan points projected onto the scan's tangent planes (no sampling bias), and W_d
zero where the closest scan point lies on the scan's border (holes: no pull toward them),
is too far, or faces the other way.  The landmark term stays to the end (trimesh's default
schedule drops it).  Vertices without data follow their neighbours through the stiffness.
A last small solve moves every vertex along its normal onto the scan (Laplacian-smoothed
heights, fitting.nonrigid.refine), which recovers detail finer than the node spacing.

Two options for surface the closest points alone do not reach: ``border_slack`` keeps a
border match whose vertex lies over the scanned side of the rim (a sharp chin seen down to
its lower edge, with the fit still inside it, has only border points nearest), and
``reverse_*`` adds the scan's own claims on its closest vertices (fitting.nonrigid.reverse).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from fitting.nonrigid import stages
from fitting.nonrigid.refine import normal_refine, normal_refine_unchecked
from headmodel.geometry import mesh_edges
from headmodel.options import with_changes
import time

__all__ = ["NricpOptions", "NricpResult", "ControlGraph", "control_graph", "nricp", "normal_refine", "DEFAULT_SCHEDULE"]

# (stiffness alpha, max correspondence distance mm, ICP iterations)
# (30 mm at the start pulls the unseen sides of a frontal scan toward the face: 20 it is)
DEFAULT_SCHEDULE = ((50.0, 20.0, 3), (20.0, 15.0, 3), (8.0, 10.0, 3), (3.0, 6.0, 3),
                    (1.2, 4.0, 3), (0.5, 3.0, 2))


@dataclass
class ControlGraph:
    """nodes (K,) vertex ids; edges (E, 2) node pairs; W (V, K) csr blend weights, rows sum to 1."""

    nodes: np.ndarray
    edges: np.ndarray
    W: sp.csr_matrix


@dataclass
class NricpResult:
    """points (V, 3) mm fitted; residual (V,) mm point-to-plane distance to the scan (NaN
    where no valid correspondence); valid (V,) bool; info: timings and counts."""

    points: np.ndarray
    residual: np.ndarray
    valid: np.ndarray
    info: dict = field(default_factory=dict)


def control_graph(V: np.ndarray, F: np.ndarray, max_nodes: int = 2500, k: int = 6) -> ControlGraph:
    """Nodes, node graph and blend weights for a template V (n, 3), F (m, 3).

    n <= max_nodes: every vertex is a node (W = I).  Otherwise nodes are voxel-grid picks
    of vertices; node cells are geodesic (multi-source Dijkstra over mesh edges), two nodes
    are linked when their cells touch, and a vertex blends its k nearest nodes with
    Sumner's weights (1 - d/d_max)^2, restricted to nodes within two links of its own cell
    (so the upper lip is not tied to the lower one).
    """
    from scipy.sparse.csgraph import dijkstra
    from scipy.spatial import cKDTree

    n = len(V)
    E = mesh_edges(F)
    if n <= max_nodes:
        return ControlGraph(np.arange(n), E, sp.identity(n, format="csr"))
    ext = np.ptp(V, axis=0)
    h = float(np.sqrt((ext[0] * ext[1] + ext[1] * ext[2] + ext[0] * ext[2]) / max_nodes))
    for _ in range(8):  # adjust the voxel so the node count lands near max_nodes
        key = np.floor((V - V.min(axis=0)) / h).astype(np.int64)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        if 0.8 * max_nodes <= inv.max() + 1 <= max_nodes:
            break
        h *= np.sqrt((inv.max() + 1) / (0.9 * max_nodes))
    centre = np.zeros((inv.max() + 1, 3))
    np.add.at(centre, inv, V)
    centre /= np.bincount(inv)[:, None]
    dist = np.linalg.norm(V - centre[inv], axis=1)
    order = np.lexsort((dist, inv))
    first = order[np.r_[True, np.diff(inv[order]) != 0]]
    nodes = np.sort(first)
    lengths = np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1) + 1e-9
    G = sp.coo_matrix((lengths, (E[:, 0], E[:, 1])), shape=(n, n)).tocsr()
    _, _, src = dijkstra(G, directed=False, indices=nodes, min_only=True, return_predecessors=True)
    node_of = -np.ones(n, np.int64)
    node_of[nodes] = np.arange(len(nodes))
    cell = np.where(src >= 0, node_of[np.maximum(src, 0)], -1)
    cell[cell < 0] = cKDTree(V[nodes]).query(V[cell < 0])[1]  # islands without a node
    cross = cell[E[:, 0]] != cell[E[:, 1]]
    NE = np.unique(np.sort(np.c_[cell[E[cross, 0]], cell[E[cross, 1]]], axis=1), axis=0)
    K = len(nodes)
    A = sp.coo_matrix((np.ones(len(NE)), (NE[:, 0], NE[:, 1])), shape=(K, K))
    A = (A + A.T + sp.identity(K)).tocsr()
    A2 = (A @ A).tocoo()
    ring2 = np.unique(A2.row.astype(np.int64) * K + A2.col)
    d, j = cKDTree(V[nodes]).query(V, k=k + 1)
    w = np.clip(1.0 - d[:, :k] / d[:, k:k + 1], 0.0, None) ** 2
    w *= np.isin(cell[:, None] * K + j[:, :k], ring2)
    own = w.sum(axis=1) <= 0
    rows = np.repeat(np.arange(n), k)
    W = sp.coo_matrix((w.ravel(), (rows, j[:, :k].ravel())), shape=(n, K)).tocsr()
    W = W + sp.coo_matrix((own.astype(float)[own], (np.flatnonzero(own), cell[own])), shape=(n, K))
    W = sp.diags(1.0 / np.asarray(W.sum(axis=1)).ravel()) @ W
    return ControlGraph(nodes, NE, W.tocsr())


def _color_agreement(Y, target, colors, max_dist) -> float:
    """Correlation in [-1, 1] of the template colours (n, c) with the scan colours at the
    closest points of Y (n, 3), both clipped to +-0.1 (so hair over the skin's edge does not
    swamp it): ~0.4 when the scan shows the texture's pattern, ~0 for unrelated colours."""
    d, j = target[3].query(Y, distance_upper_bound=max_dist)
    ok = np.isfinite(d)
    if ok.sum() < 10:
        return 0.0
    a = np.clip(np.asarray(colors[0], float)[ok], -0.1, 0.1)
    b = np.clip(np.asarray(colors[1], float)[j[ok]], -0.1, 0.1)
    a, b = a - a.mean(axis=0), b - b.mean(axis=0)
    return float((a * b).sum() / max(np.sqrt((a * a).sum() * (b * b).sum()), 1e-12))


@dataclass(frozen=True)
class NricpOptions:
    """Settings of :func:`nricp`, and its per-call inputs besides the template and the scan: landmarks,
    fit_mask, graph, init_points, colors and the reverse_* arrays are data, the rest is tuning (meanings
    in :func:`nricp`'s docstring)."""

    landmarks: object = None
    landmark_weight: float = 3.0
    fit_mask: np.ndarray | None = None
    schedule: object = DEFAULT_SCHEDULE
    gamma: float = 1.0
    max_nodes: int = 2500
    min_cos: float = 0.5
    refine_steps: int = 2
    refine_smooth: float = 1.0
    graph: ControlGraph | None = None
    init_points: np.ndarray | None = None
    colors: object = None
    color_weight: float = 0.0
    color_stages: int = 0
    min_color_agreement: float = 0.2
    border_slack: float | None = None
    reverse_weight: float = 0.0
    reverse_stages: int = 0
    reverse_mask: np.ndarray | None = None
    reverse_points: np.ndarray | None = None
    reverse_slide: np.ndarray | None = None
    slide_stages: int | None = None


def nricp(V: np.ndarray, F: np.ndarray, target_points: np.ndarray, target_normals: np.ndarray,
          target_border: np.ndarray | None = None, options: NricpOptions | None = None,
          **changes) -> NricpResult:
    """Fit template V (n, 3) mm, F (m, 3) to a scan (target_points (M, 3) mm, unit normals
    (M, 3), border flags (M,) bool).  landmarks: (vertex ids (L,), positions (L, 3)) or
    (vertex ids (L, 3), bary (L, 3), positions (L, 3)); fit_mask (n,) bool: vertices allowed
    a data term.  init_points (n, 3): a first guess of the fit (the seed's scaling); the
    affines start there, while the stiffness keeps measuring against the template V, so
    the kinks of a piecewise initialisation are not frozen in.  colors: (template (n, c),
    scan (M, c)) comparable colours; in the last ``color_stages`` stages of the schedule the
    correspondences are closest in [position, color_weight * colour] (mm per colour unit)
    and point-to-point, provided the colours agree (correlation of template colours with
    the scan's at the closest points, ``info["color_agreement"]``) at least
    ``min_color_agreement`` when those stages begin.  border_slack (mm): matches on border
    points count when their tangential offset is below it (None: no border match counts).
    reverse_weight > 0: in the last ``reverse_stages`` stages and the refinement, scan
    points (``reverse_points`` (M,) bool, default all) also claim their closest vertex
    (``reverse_mask`` (n,) bool, default all; point-to-point on ``reverse_slide`` (n,) bool,
    those in the last ``slide_stages``, default reverse_stages), see fitting.nonrigid.reverse.
    Returns NricpResult with points (n, 3).
    """
    o = with_changes(NricpOptions, options, changes)
    landmarks, landmark_weight, fit_mask, schedule = o.landmarks, o.landmark_weight, o.fit_mask, o.schedule
    gamma, max_nodes, min_cos, refine_steps = o.gamma, o.max_nodes, o.min_cos, o.refine_steps
    refine_smooth, graph, init_points, colors = o.refine_smooth, o.graph, o.init_points, o.colors
    color_weight, color_stages, min_color_agreement = o.color_weight, o.color_stages, o.min_color_agreement
    border_slack, reverse_weight, reverse_stages = o.border_slack, o.reverse_weight, o.reverse_stages
    reverse_mask, reverse_points, reverse_slide = o.reverse_mask, o.reverse_points, o.reverse_slide
    slide_stages = o.slide_stages

    t0 = time.perf_counter()
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    target = stages.scan_target(target_points, target_normals, target_border)
    col = stages.colour_match(target[0], colors, color_weight, color_stages)
    g = graph or control_graph(V, F, max_nodes)
    system = stages.affine_system(V, g, gamma, landmarks, landmark_weight)
    mask = np.ones(len(V), bool) if fit_mask is None else np.asarray(fit_mask, bool)
    rev = stages.reverse_claims(mask, reverse_weight, reverse_stages, reverse_mask, reverse_points,
                                reverse_slide, slide_stages)
    X = stages.initial_affines(system, len(g.nodes), init_points)
    t_setup = time.perf_counter() - t0
    solves = 0
    info = {}
    for stage, (alpha, max_dist, iters) in enumerate(schedule):
        use_col = None
        if col is not None and stage >= len(schedule) - color_stages:
            if "color_agreement" not in info:
                Y = stages.fitted_points(system, X)
                info["color_agreement"] = _color_agreement(Y, target, colors, max_dist)
            use_col = col if info["color_agreement"] >= min_color_agreement else None
        claims = None if rev is None else _stage_claims(rev, len(schedule) - stage)
        X, n = stages.run_stage(X, system, F, target, mask, claims, (alpha, max_dist, iters), min_cos,
                                use_col, border_slack)
        solves += n
    Y = stages.fitted_points(system, X)
    t_nricp = time.perf_counter() - t0
    Y = normal_refine_unchecked(Y, F, target, mask, landmarks, refine_steps, refine_smooth,
                       max_dist=schedule[-1][1], min_cos=min_cos, border_slack=border_slack,
                       reverse=rev)
    res, ok = stages.final_residual(Y, F, target, schedule[-1][1], min_cos, border_slack, mask)
    info.update({"nodes": len(g.nodes), "solves": solves, "setup_s": t_setup, "nricp_s": t_nricp,
                 "total_s": time.perf_counter() - t0})
    return NricpResult(Y, res, ok, info)


def _stage_claims(rev: dict, left: int) -> dict | None:
    """The claims active with ``left`` stages to go (this one included): all of them, only
    the slide vertices' (their folds need the early stages' reach), or none."""
    plane, slide = rev["stages"]
    if left <= plane:
        return rev
    if left <= slide:
        return {**rev, "mask": rev["mask"] & np.asarray(rev["slide"], bool)}
    return None

