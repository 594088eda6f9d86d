"""Islands of grid labels: which labels the junction graph confirms, a second prediction
warped through them, moving an island a node off back to where its photo edges say,
dropping small islands that contradict the rest, and dropping lone labels.

An island is a connected group of labelled junctions whose photo edges join grid neighbours.
A patch labelled one row off agrees with itself, so only its relation to the rest shows it:
a junction of it lies a photo edge or two from a junction of the main island whose label is
farther on the grid than that (a photo path between junctions follows the grid's lines, so
it cannot be shorter than their grid distance).  The same test also flags correct patches
behind a spurious photo edge (across closed lips, where the two lip lines touch), so an
island that contradicts is not trusted for the warp; only a small one is dropped outright.

``jn`` / ``mn`` throughout: per junction / per grid node the set of its photo / grid
neighbours (``grid_label._neighbours``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["islands", "contradicts", "trusted_junctions", "warp_from_labels", "drop_islands", "drop_lone", "shift_islands",
           "quad_corner"]


def islands(labels: np.ndarray, jn: list, mn: list) -> np.ndarray:
    """(J,) int component of each junction in the graph of photo edges whose two labels
    (J,) int64 (-1: none) are grid neighbours."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = [], []
    for j in np.flatnonzero(labels >= 0).tolist():
        for k in jn[j]:
            if k > j and labels[k] >= 0 and labels[k] in mn[labels[j]]:
                a.append(j)
                b.append(k)
    n = len(labels)
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def contradicts(members: np.ndarray, labels: np.ndarray, kept: np.ndarray, jn: list, mn: list,
                reach: int = 2) -> bool:
    """Whether a kept junction (kept (J,) bool) within ``reach`` photo edges of one of
    members (k,) int has a label farther than that many grid edges from the member's."""
    for j in members.tolist():
        ring, seen = {j}, {j}
        ball, bseen = {labels[j]}, {labels[j]}
        for _ in range(reach):
            ring = {k for r in ring for k in jn[r]} - seen
            seen |= ring
            ball = {b for a in ball for b in mn[a]} - bseen
            bseen |= ball
            if any(kept[k] and labels[k] not in bseen for k in ring):
                return True
    return False


def _by_size(labels: np.ndarray, jn: list, mn: list):
    """Islands largest first: yields (members (k,) int64, size)."""
    lab = np.flatnonzero(labels >= 0)
    if len(lab) == 0:
        return
    comp = islands(labels, jn, mn)
    size = np.bincount(comp[lab])
    for c in np.argsort(-size, kind="stable"):
        if size[c] == 0:
            break
        yield lab[comp[lab] == c], int(size[c])


def trusted_junctions(labels: np.ndarray, jn: list, mn: list, reach: int = 2, min_size: int = 4) -> np.ndarray:
    """(J,) bool labelled junctions the graph confirms: the largest island, then, largest
    first, every island of at least min_size junctions that does not contradict those
    already taken (a lone label far from the rest is confirmed by nothing)."""
    kept = np.zeros(len(labels), bool)
    for members, size in _by_size(labels, jn, mn):
        if not kept.any() or (size >= min_size and not contradicts(members, labels, kept, jn, mn, reach)):
            kept[members] = True
    return kept


def drop_islands(labels: np.ndarray, jn: list, mn: list, min_size: int, reach: int = 2) -> np.ndarray:
    """(J,) labels without the islands of fewer than min_size junctions that contradict the
    islands kept before them (largest first); larger islands are kept (1: drop nothing)."""
    if min_size <= 1 or not (labels >= 0).any():
        return labels
    kept = np.zeros(len(labels), bool)
    for members, size in _by_size(labels, jn, mn):
        if kept.any() and size < min_size and contradicts(members, labels, kept, jn, mn, reach):
            continue
        kept[members] = True
    out = labels.copy()
    out[~kept] = -1
    return out


def warp_from_labels(pred: np.ndarray, pred_ok: np.ndarray, labels: np.ndarray, junctions: np.ndarray,
                     trust: np.ndarray, smoothing: float = 100.0) -> np.ndarray:
    """(N, 2) the projection pred (N, 2) of the nodes pred_ok (N,) bool moved by a smooth
    thin-plate warp through the trusted (J,) bool labelled junctions (J, 2): node
    labels[j] to junction j.  Unlike the first warp (nearest junctions, which can be a
    node along), its pairs are labels the graph confirmed; pairs it cannot follow (a wrong
    label in a trusted island) are left out and the warp refitted."""
    from scipy.interpolate import RBFInterpolator

    idx = np.flatnonzero(trust & (labels >= 0))
    src, d = pred[labels[idx]], junctions[idx] - pred[labels[idx]]
    for _ in range(3):
        rbf = RBFInterpolator(src, d, kernel="thin_plate_spline", smoothing=smoothing)
        r = np.linalg.norm(rbf(src) - d, axis=1)
        ok = r < max(1.5, 3.0 * float(np.median(r)))
        if ok.all() or ok.sum() < 12:
            break
        src, d = src[ok], d[ok]
    out = pred.copy()
    vis = np.flatnonzero(pred_ok)
    out[vis] = pred[vis] + rbf(pred[vis])
    return out


def drop_lone(labels: np.ndarray, jn: list, mn: list) -> np.ndarray:
    """(J,) labels (J,) int64 without the lone ones: a label none of whose photo neighbours
    carries a grid neighbour of its node (an island of one).  Nothing confirms such a label
    and, where the prediction is a node spacing off (seeds 8 and 12's side photos), about
    half of them were wrong; where it is right (seeds 1-7) there were 0-2 per photo."""
    out = labels.copy()
    for j in np.flatnonzero(labels >= 0).tolist():
        if not any(labels[k] >= 0 and labels[k] in mn[labels[j]] for k in jn[j]):
            out[j] = -1
    return out


def shift_islands(labels: np.ndarray, jn: list, mn: list, allowed: np.ndarray) -> np.ndarray:
    """(J,) labels with each island that contradicts the islands kept before it (largest
    first) moved one node along the grid, when the move makes it agree with them.

    Where the projection is a row off (seed 11's long chin: its under-chin rows crowd to
    16-30 px in the front photo, the model put them ~30 px high), seeds take the next row's
    labels and the patch agrees with itself; the photo edge from the main grid into it says
    which node its first junction is: the common grid neighbour c of the two labels (a, b).
    Mapping a -> c, and each further label a2 of the patch to the neighbour of a2 that
    completes the grid quad (a1, a2, sigma(a2), sigma(a1)) -- or to a1 itself, for a photo
    edge along the move -- gives the patch's moved labels; they are taken only when the moved
    patch contradicts nothing kept, its nodes are free and allowed (N,) bool (seen), and the
    move is the same for every contradicting edge.  A correct patch behind a spurious edge
    (closed lips) fails that test: its other edges into the main grid contradict the move."""
    out = labels.copy()
    kept = np.zeros(len(labels), bool)
    for members, size in list(_by_size(labels, jn, mn)):
        if kept.any() and contradicts(members, out, kept, jn, mn, reach=1):
            moved = _moved(members, out, kept, jn, mn, allowed)
            if moved is not None:
                out[members] = moved
        kept[members] = True
    return out


def quad_corner(mn: list, a1: int, a2: int, s1: int) -> set:
    """Where a move that takes grid node a1 to its neighbour s1 takes a1's neighbour a2 (not
    s1): the corner closing the grid quad (a1, a2, ?, s1), or a1 itself when a2 lies behind
    a1 along the move; a set of more or fewer than one node where the grid is not a quad
    there (three or five lines meet)."""
    common = (mn[a2] & mn[s1]) - {s1}
    return {a1} if common == {a1} else common - {a1}


def _moved(members: np.ndarray, labels: np.ndarray, kept: np.ndarray, jn: list, mn: list, allowed):
    """(k,) the island's labels moved one node (see shift_islands), or None."""
    mem = set(members.tolist())
    cands: dict[int, set] = {}
    for j in members.tolist():
        for k in jn[j]:
            if kept[k] and k not in mem and labels[k] not in mn[labels[j]] and labels[k] != labels[j]:
                # j's node is a grid neighbour of both: of its label (one off) and of k's
                c = mn[labels[j]] & mn[labels[k]]
                cands[j] = cands[j] & c if j in cands else set(c)
    if not cands or not all(cands.values()):
        return None
    sigma = {j: next(iter(c)) for j, c in cands.items() if len(c) == 1}
    queue = list(sigma)
    while queue:
        j1 = queue.pop()
        a1, s1 = labels[j1], sigma[j1]
        for j2 in jn[j1]:
            a2 = labels[j2]
            if j2 not in mem or j2 in sigma or a2 not in mn[a1] or a2 == s1:
                continue
            c = quad_corner(mn, a1, a2, s1)
            if len(c) == 1:
                sigma[j2] = next(iter(c))
                queue.append(j2)
    if len(sigma) != len(mem) or any(sigma[j] not in c for j, c in cands.items()):
        return None
    new = np.array([sigma[j] for j in members.tolist()], np.int64)
    others = set(labels[labels >= 0].tolist()) - set(labels[members].tolist())
    if len(set(new.tolist())) != len(new) or others & set(new.tolist()) or not allowed[new].all():
        return None
    trial = labels.copy()
    trial[members] = new
    return None if contradicts(members, trial, kept, jn, mn) else new
