"""Which generic-head grid node each detected junction is.

The synthetic photos carry no anchor marks (``synth/photos.py``: the painted lines
are the Face's edge loops, nothing else), so the labels start from the **projection of the
current model estimate** (:mod:`fitting.photo.pose` places the generic head; the fit then
re-projects its own better estimate) and the **graph** checks and propagates them:

1. coarse-to-fine alignment: mutual nearest neighbours between predicted nodes and
   junctions, within a shrinking radius, drive a smooth 2-D warp (thin-plate RBF) of the
   prediction onto the photo, so a head that is taller or wider than the estimate still
   lines up locally;
2. seeds: mutual nearest neighbours closer than a share of the local node spacing, and
   clearly nearer (SEED_RATIO) than to any node that may show at a grazing angle;
3. graph check: a seed is kept when its labelled photo neighbours are, at least as often
   as not, grid neighbours of its node;
4. propagation: an unlabelled junction next to a labelled one takes the free grid neighbour
   of that node predicted nearest to it, when that one is clearly nearer than the next.
5. second pass: the labels of 1-4 that the graph confirms (:mod:`fitting.photo.grid_islands`:
   the main island and those that do not contradict it) drive a thin-plate warp of the
   projection, and 2-4 run again on it: the first warp pairs nodes with their nearest
   junctions, which where the estimate is a node spacing off along a line is the next
   node's, and that patch then agrees with itself;
6. islands: a group of labels that agree with each other but contradict the main grid
   across photo edges is moved one node along the grid when those edges say where to (a
   row off under a long chin); then (optional, the fit's last round) a small such group
   that is left (a pair one row off) is dropped, and so (also optional) are lone labels
   that no photo neighbour confirms.

Labels are model node indices (into ``GridModel.nodes``), so the two views are labelled in
one vocabulary and matched by it.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from fitting.photo.grid_islands import drop_islands, drop_lone, shift_islands, trusted_junctions, warp_from_labels
from headmodel.options import with_changes
from collections import deque

__all__ = ["LabelOptions", "label_view", "warp_prediction", "local_spacing", "neighbours"]


SEED_RATIO = 2.0
"""A seed's junction must be this many times nearer to its node's prediction than to any
other node that may show."""


def local_spacing(uv: np.ndarray) -> np.ndarray:
    """(N,) distance from each point (N, 2) to its nearest other point."""
    from scipy.spatial import cKDTree

    if len(uv) < 2:
        return np.full(len(uv), np.inf)
    d, _ = cKDTree(uv).query(uv, k=2)
    return d[:, 1]


def _mutual(a: np.ndarray, b: np.ndarray, r: np.ndarray | float):
    """Mutual nearest pairs (ia, ib) between points a (n, 2) and b (m, 2) within r (n,) or scalar."""
    from scipy.spatial import cKDTree

    if len(a) == 0 or len(b) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    dab, jab = cKDTree(b).query(a)
    _, jba = cKDTree(a).query(b)
    ia = np.flatnonzero((jba[jab] == np.arange(len(a))) & (dab < r))
    return ia, jab[ia]


def warp_prediction(pred: np.ndarray, junctions: np.ndarray,
                    schedule=((16.0, 3000.0), (10.0, 1000.0), (6.0, 300.0), (4.0, 100.0))) -> np.ndarray:
    """(N, 2) predicted node pixels pred (N, 2) warped onto junctions (J, 2).

    schedule : (radius px, RBF smoothing) pairs, coarse to fine; a pair also needs to be
    closer than 0.7 of the node's predicted spacing (it cannot be its neighbour's junction).
    The warp stays smooth (it never interpolates single pairs) and is refitted without the
    pairs it cannot follow, so a wrong pair neither bends it nor becomes a label."""
    from scipy.interpolate import RBFInterpolator

    cur = _affine_icp(pred.copy(), junctions, schedule[0][0])
    spacing = local_spacing(pred)
    for radius, smooth in schedule:
        ia, ib = _mutual(cur, junctions, np.minimum(radius, 0.7 * spacing))
        if len(ia) < 12:
            continue
        d = junctions[ib] - cur[ia]
        for _ in range(2):
            rbf = RBFInterpolator(cur[ia], d, kernel="thin_plate_spline", smoothing=smooth)
            r = np.linalg.norm(rbf(cur[ia]) - d, axis=1)
            ok = r < max(1.5, 3.0 * float(np.median(r)))
            if ok.all() or ok.sum() < 12:
                break
            ia, ib, d = ia[ok], ib[ok], d[ok]
        cur = cur + rbf(cur)
    return cur


def _affine_icp(cur: np.ndarray, junctions: np.ndarray, radius: float, iterations: int = 12,
                keep: float = 0.6) -> np.ndarray:
    """(N, 2) points cur (N, 2) moved by the 2-D affine map that best lays them on the
    junctions (J, 2): nearest neighbours within radius, the closest share ``keep`` of them
    (trimmed ICP), so a global misfit of scale and shift goes before any local matching."""
    from scipy.spatial import cKDTree

    tree = cKDTree(junctions)
    for _ in range(iterations):
        d, j = tree.query(cur, distance_upper_bound=radius)
        ok = np.isfinite(d)
        if ok.sum() < 12:
            break
        idx = np.flatnonzero(ok)
        idx = idx[np.argsort(d[idx])[: max(12, int(keep * len(idx)))]]
        A = np.hstack([cur[idx], np.ones((len(idx), 1))])
        M, *_ = np.linalg.lstsq(A, junctions[j[idx]], rcond=None)
        new = np.hstack([cur, np.ones((len(cur), 1))]) @ M
        step = float(np.abs(new - cur).max())
        cur = new
        if step < 0.05:
            break
    return cur


@dataclass(frozen=True)
class LabelOptions:
    """Settings of :func:`label_view` and its optional near-prediction mask (meanings in its docstring)."""

    seed_share: float = 0.4
    prop_share: float = 0.5
    min_spacing_px: float = 6.0
    seed_spacing_px: float = 12.0
    warp: bool = True
    pred_near: np.ndarray | None = None
    min_island: int = 1
    relabel: bool = True
    lone: bool = False
    shift: bool = True


def label_view(junctions: np.ndarray, jedges: np.ndarray, pred: np.ndarray, pred_ok: np.ndarray,
               adj: np.ndarray, options: LabelOptions | None = None,
               **changes) -> tuple[np.ndarray, np.ndarray]:
    """Grid-node labels of a photo's junctions.

    junctions (J, 2) px; jedges (E, 2) int64 junction graph; pred (N, 2) projected grid
    nodes of the current estimate; pred_ok (N,) bool the nodes this camera sees; adj (A, 2)
    int64 grid-node adjacency.  seed_share / prop_share: largest distance of a seed /
    propagated label, as a share of the local node spacing; nodes predicted closer than
    min_spacing_px to another (ear folds, eye and mouth corners, nostrils: the lines merge
    there) are left unlabelled rather than guessed.  Seeds (and the warp) use only nodes at
    least seed_spacing_px apart, where a prediction a few pixels off cannot pick a
    neighbour's junction; denser nodes are reached by propagation along the photo's graph,
    so a labelled region grows by adjacency and cannot slip by one row.  pred_near (N,) bool:
    nodes that may show at all (seen at a grazing angle, say; default pred_ok): a junction
    nearer to one of them than to the candidate is not given the candidate's label.
    min_island: islands of fewer labelled junctions that contradict the main grid are
    dropped (:func:`fitting.photo.grid_islands.drop_islands`; 1: none).  relabel: label a second
    time from the projection warped through the graph-confirmed labels of the first
    (:func:`fitting.photo.grid_islands.warp_from_labels`).  lone: drop labels that no photo
    neighbour confirms (:func:`fitting.photo.grid_islands.drop_lone`; the fit's last labelling).
    shift: move an island that contradicts the main grid one node along it when its photo
    edges into the main grid say so (:func:`fitting.photo.grid_islands.shift_islands`).
    returns labels (J,) int64 node index or -1, and the warped prediction (N, 2)."""
    o = with_changes(LabelOptions, options, changes)
    seed_share, prop_share, min_spacing_px = o.seed_share, o.prop_share, o.min_spacing_px
    seed_spacing_px, warp, pred_near, min_island = o.seed_spacing_px, o.warp, o.pred_near, o.min_island
    relabel, lone, shift = o.relabel, o.lone, o.shift
    n_j, n = len(junctions), len(pred)
    labels = np.full(n_j, -1, np.int64)
    vis = np.flatnonzero(pred_ok)
    if n_j == 0 or len(vis) == 0:
        return labels, pred.copy()
    uv = pred.copy()
    if warp:
        sel = vis[local_spacing(pred[vis]) >= max(min_spacing_px, seed_spacing_px)]
        if len(sel) < 12:
            sel = vis
        uv[sel] = warp_prediction(pred[sel], junctions)
    jn = neighbours(jedges, n_j)
    mn = neighbours(adj, n)
    args = (junctions, pred_ok, jn, mn, seed_share, prop_share, min_spacing_px, seed_spacing_px, pred_near)
    labels, ok = _label_pass(uv, *args)
    if relabel:
        # the warp pairs nodes with their nearest junctions, and where the estimate is off by
        # about a node spacing along a line (a wide face's outer eye corner) it pairs them
        # one node along; the labels the graph confirms then show where the grid really is,
        # and a warp through them alone puts the prediction right there too
        trust = trusted_junctions(labels, jn, mn)
        if trust.sum() >= 12:
            uv2 = warp_from_labels(pred, pred_ok, labels, junctions, trust)
            (labels, ok), uv = _label_pass(uv2, *args), uv2
    if shift:
        # a patch a node off that touches the main grid: moved where its photo edges say
        labels = shift_islands(labels, jn, mn, ok)
    labels = drop_islands(labels, jn, mn, min_island)
    return (drop_lone(labels, jn, mn) if lone else labels), uv


def _label_pass(uv, junctions, pred_ok, jn, mn, seed_share, prop_share, min_spacing_px, seed_spacing_px,
                pred_near) -> tuple[np.ndarray, np.ndarray]:
    """(J,) labels from the prediction uv (N, 2): seeds, graph check, propagation; and
    (N,) bool the nodes it trusted (predicted visible, not crowded)."""
    from scipy.spatial import cKDTree

    n_j, n = len(junctions), len(uv)
    labels = np.full(n_j, -1, np.int64)
    vis = np.flatnonzero(pred_ok)
    spacing = np.full(n, np.inf)
    spacing[vis] = local_spacing(uv[vis])
    ia, ib = _mutual(uv[vis], junctions, seed_share * spacing[vis])
    keep = spacing[vis[ia]] >= max(min_spacing_px, seed_spacing_px)
    if pred_near is not None and len(ia) and (pred_near | pred_ok).sum() >= 2:
        # nodes seen at a grazing angle are no seeds but may show (a cheek's far side in a
        # side photo): a seed's junction must be clearly nearer its node than any of them
        cand = np.flatnonzero(pred_near | pred_ok)
        dn, nn = cKDTree(uv[cand]).query(junctions[ib], k=2)
        keep &= (cand[nn[:, 0]] == vis[ia]) & (dn[:, 1] >= SEED_RATIO * dn[:, 0])
    labels[ib[keep]] = vis[ia[keep]]
    ok = pred_ok & (spacing >= min_spacing_px)
    for _ in range(2):
        labels = _graph_check(labels, jn, mn)
    near = np.flatnonzero(ok if pred_near is None else (pred_near | ok))
    return _propagate(labels, junctions, uv, ok, spacing, jn, mn, prop_share, uv[near], near), ok


def neighbours(edges: np.ndarray, n: int) -> list[set]:
    """Per point of n the set of its neighbours along edges (E, 2) int64."""
    out = [set() for _ in range(n)]
    for a, b in np.asarray(edges, dtype=np.int64).tolist():
        out[a].add(b)
        out[b].add(a)
    return out


def _graph_check(labels: np.ndarray, jn: list, mn: list) -> np.ndarray:
    """Drop labels whose labelled photo neighbours disagree with the grid more than agree."""
    out = labels.copy()
    for j in np.flatnonzero(labels >= 0).tolist():
        a = labels[j]
        nb = [labels[k] for k in jn[j] if labels[k] >= 0]
        agree = sum(1 for b in nb if b in mn[a])
        if nb and (agree == 0 or agree < len(nb) - agree):
            out[j] = -1
    return out


def _propagate(labels, junctions, uv, ok, spacing, jn, mn, share, near_uv, near) -> np.ndarray:
    """Breadth-first: label unlabelled photo neighbours from labelled junctions."""

    from scipy.spatial import cKDTree

    _, nearest = cKDTree(near_uv).query(junctions)
    nearest = near[nearest]
    labels = labels.copy()
    used = np.zeros(len(uv), bool)
    used[labels[labels >= 0]] = True
    queue = deque(np.flatnonzero(labels >= 0).tolist())
    while queue:
        j = queue.popleft()
        a = labels[j]
        cand = [b for b in mn[a] if ok[b] and not used[b]]
        if not cand:
            continue
        for k in jn[j]:
            if labels[k] >= 0 or not cand:
                continue
            d = np.linalg.norm(uv[cand] - junctions[k], axis=1)
            o = np.argsort(d)
            b = cand[o[0]]
            # the nearest of all predicted nodes must also be near: not a stray junction
            if d[o[0]] > share * spacing[b] or (len(o) > 1 and d[o[1]] < 1.5 * d[o[0]]) or nearest[k] != b:
                continue
            others = [labels[m] for m in jn[k] if labels[m] >= 0]
            if any(x not in mn[b] for x in others):
                continue
            # a junction hanging off one labelled neighbour must sit close to its prediction
            if len(others) < 2 and d[o[0]] > 0.5 * share * spacing[b]:
                continue
            labels[k] = b
            used[b] = True
            cand.remove(b)
            queue.append(k)
    return labels
