"""A patch of the grid labelled a node off, moved back: the label-and-deform rounds' fixed
point broken by trying the patch one node along each grid direction.

A patch labelled a row off agrees with itself, and the fit bends the face to meet it, so the
next labelling predicts the same wrong rows again (docs/photo_study.md "Where the labels are
lost": the refused-for-off-paint pairs are those whose fitted shape is a node off over a
patch).  The paint says where it went wrong (fitting.photo.evidence: lines off the paint
where the patch meets the rest), but not which way to move it; a translation of an island
along the grid (each neighbour of one of its nodes as that node's new label, the rest by
completing grid quads, as grid_islands.shift_islands does for an island whose photo edges
say where to) is one candidate per direction, and the fit's evidence judges each.

``jn`` / ``mn`` as in fitting.photo.grid_islands: per junction / per grid node the set of
its photo / grid neighbours.
"""

from __future__ import annotations

import numpy as np

from fitting.photo.grid_islands import islands, quad_corner
from fitting.photo.grid_label import neighbours

__all__ = ["MIN_PATCH", "MIN_REACHED", "MAX_PATCHES", "patch_islands", "translated", "best_translation"]

MIN_PATCH = 4
"""Islands of fewer labelled junctions are not moved: the last labelling drops the small
ones that contradict the rest (fitting.photo.rounds.MIN_ISLAND)."""

MIN_REACHED = 0.8
"""Share of an island's junctions the quad rule must reach for its translation to count:
at the grid's irregular nodes (three or five lines meet) a quad is not unique and those
junctions are left unlabelled instead."""

MAX_PATCHES = 6
"""Islands per photo whose moves are tried, largest first: each move costs a refit (about a
second); a patch a row off is one of the larger islands (synthetic seed 13's forehead: the
second of four, 24 junctions)."""


def best_translation(labels: dict, jedges: dict, adj: np.ndarray, allowed: np.ndarray, judge, *,
                     at_least: float = 0.0, max_patches: int = MAX_PATCHES):
    """The best refit over every island of every photo moved one node each way.

    labels {view: (J,) int64}; jedges {view: (E, 2) int64 junction graph}; adj (A, 2) int64
    grid-node adjacency; allowed (N,) bool nodes that may be labelled.  judge(labels {view:
    (J,)}) -> (headroom, labelled, result): the refit from those labels, its evidence's
    headroom (>= 0: accepted) and how many junctions its own labelling took.  A move counts
    only when its headroom is at least at_least (0: accepted) and it labels at least as many
    junctions as labels did (a refit that drops labels also drops the lines they would
    judge).  returns (headroom, result, {'view', 'junctions': the island's size}) of the
    highest headroom, or None."""
    mn = neighbours(adj, len(allowed))
    before = sum(int((lab >= 0).sum()) for lab in labels.values())
    best = None
    for view, lab in labels.items():
        jn = neighbours(jedges[view], len(lab))
        for members in patch_islands(lab, jn, mn, largest=True)[:max_patches]:
            for trial in translated(members, lab, jn, mn, allowed):
                room, labelled, result = judge({**labels, view: trial})
                if room >= at_least and labelled >= before and (best is None or room > best[0]):
                    best = (room, result, {"view": view, "junctions": int(len(members))})
    return best


def patch_islands(labels: np.ndarray, jn: list, mn: list, *, min_size: int = MIN_PATCH,
                  largest: bool = False) -> list[np.ndarray]:
    """Members (k,) int64 of each island (grid_islands.islands) of labels (J,) int64 with at
    least min_size junctions, largest first; the largest island itself only when largest."""
    lab = np.flatnonzero(labels >= 0)
    if len(lab) == 0:
        return []
    comp = islands(labels, jn, mn)
    size = np.bincount(comp[lab])
    order = [c for c in np.argsort(-size, kind="stable") if size[c] >= min_size]
    return [lab[comp[lab] == c] for c in (order if largest else order[1:])]


def translated(members: np.ndarray, labels: np.ndarray, jn: list, mn: list, allowed: np.ndarray,
               *, min_reached: float = MIN_REACHED) -> list[np.ndarray]:
    """Candidate labels (J,) int64: labels with the island members (k,) moved one node along
    each grid direction, one array per direction that moves it.  The anchor (the member
    whose node has most grid neighbours) takes each of its neighbours in turn; the quad rule
    carries the move along the island's photo edges.  A member the rule does not reach, whose
    new node is not allowed (N,) bool, or is taken by a label outside the island, is left
    unlabelled; a move that reaches under min_reached of the island is not offered."""
    mem = set(members.tolist())
    anchor = max(members.tolist(), key=lambda j: len(mn[labels[j]]))
    outside = set(labels[labels >= 0].tolist()) - set(labels[members].tolist())
    out = []
    for c in sorted(mn[labels[anchor]]):
        sigma = _carried(anchor, c, mem, labels, jn, mn)
        ok = {j: s for j, s in sigma.items() if allowed[s] and s not in outside}
        if len(ok) < min_reached * len(mem) or len(set(ok.values())) != len(ok):
            continue
        trial = labels.copy()
        trial[members] = -1
        trial[list(ok)] = list(ok.values())
        out.append(trial)
    return out


def _carried(anchor: int, target: int, mem: set, labels: np.ndarray, jn: list, mn: list) -> dict:
    """{junction: new node} for the island mem moved so that anchor's node goes to its grid
    neighbour target: breadth-first over photo edges between grid neighbours, each step
    closing the grid quad (a1, a2, sigma(a2), sigma(a1)); along the move sigma(a2) is a1, or
    the node past sigma(a1) on the line through a1 and a2."""
    sigma = {anchor: target}
    queue = [anchor]
    while queue:
        j1 = queue.pop(0)
        a1, s1 = labels[j1], sigma[j1]
        for j2 in jn[j1]:
            a2 = labels[j2]
            if j2 not in mem or j2 in sigma or a2 not in mn[a1]:
                continue
            if a2 == s1:
                # ahead along the move: the neighbour of s1 that is not a1 nor beside a1
                c = {x for x in mn[s1] - {a1} if x not in mn[a1] and not (mn[x] & mn[a1]) - {s1}}
            else:
                c = quad_corner(mn, a1, a2, s1)
            if len(c) == 1:
                sigma[j2] = next(iter(c))
                queue.append(j2)
    return sigma
