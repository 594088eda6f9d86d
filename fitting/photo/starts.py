"""Which start pose of the photo fit to keep, trying as few as will do.

:func:`fitting.photo.pose.initial_pose` offers several starts: the grid's own pose, or,
when that is off the head's outline, the outline's; then the outline's with each outline
weight of its chamfer fit; each costs a chamfer fit and a full label/deform run.  The first
is kept unless its labels take up clearly few of the photos' junctions (a cheek one column
off leaves it unlabelled, or wrongly labelled and then dropped; a start a row off stops the
growth) or its own evidence refuses it (fitting.photo.evidence: a patch labelled a row off
leaves grid lines off the paint or squeezed; seed 14's first start squeezed its upper lip,
its later ones did not); only then do the others run, and of those the evidence accepts,
the one whose labels take up most junctions is kept (fitting.photo.checks then refuses it
if that is still too few, or if no start was accepted).
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["best_start", "GOOD_COVER"]

GOOD_COVER = 0.47
"""Share of all junctions (both views together) a start's labels must take up to be kept
without trying the others: seeds 1-6 cover 0.63-0.70 at the defaults; a start locked one
column off covered about half that."""


def covered(labels: dict, n_junctions: dict, counted: dict | None = None) -> float:
    """Share of the junctions ({view: count}) labelled ({view: (J,) int64, -1 none}); with
    counted ({view: (J,) bool}) only those junctions count, on both sides of the share
    (n_junctions is then not used)."""
    if counted is not None:
        labels = {v: np.where(counted[v], lab, -1) for v, lab in labels.items()}
        n_junctions = {v: int(counted[v].sum()) for v in labels}
    return sum(int((lab >= 0).sum()) for lab in labels.values()) / max(1, sum(n_junctions.values()))


def best_start(starts: list, run, n_junctions: dict, good_cover: float = GOOD_COVER, sec: dict | None = None,
               covers: list | None = None, passes=None, counted: dict | None = None):
    """Run starts until one covers well.

    starts : [(4, 4) pose, or a function of no arguments giving one or None (computed only
    when reached; its seconds go to sec['initial_pose_s']; None: no such start, skipped)];
    run(M) -> (rest, Vcur, labels, report) with labels {view: (J,)}; n_junctions {view: int}.
    covers: filled with each tried start's cover (share of junctions labelled).
    passes(result of run) -> bool: whether its own evidence accepts the start (default all
    do); a start that covers well but does not pass makes the others run too, and of the
    starts that pass the one covering most is kept (of all, when none passes).  counted: the
    junctions the cover counts (see :func:`covered`).
    returns ((M, rest, Vcur, labels, report) of the start kept, number of starts tried)."""
    runs, shares, passed = [], [], []
    for start in starts:
        if callable(start):
            t = time.perf_counter()
            start = start()
            if sec is not None:
                sec["initial_pose_s"] = sec.get("initial_pose_s", 0.0) + time.perf_counter() - t
            if start is None:           # the start found nothing to stand on
                continue
            start = np.asarray(start)
        runs.append((start, *run(start)))
        share = covered(runs[-1][3], n_junctions, counted)
        shares.append(share)
        if covers is not None:
            covers.append(round(share, 3))
        passed.append(passes is None or bool(passes(runs[-1][1:])))
        if share >= good_cover and passed[-1]:
            return runs[-1], len(runs)
    pool = [k for k in range(len(runs)) if passed[k]] or list(range(len(runs)))
    return runs[max(pool, key=lambda k: shares[k])], len(runs)
