"""An expression or viseme prior as its own combination of low-level motions.

MPEG-4 expressions (FAP 2) and visemes (FAP 1) are in practice sums of low-level FAPs: joy
raises and stretches the lip corners, lifts the cheeks and narrows the lids, viseme aa
opens the jaw and lifts the upper lip.  One person's joy is their own mix of these (more
corner, less jaw), which the generic joy table at a free amplitude cannot express: its
fitted shape is the generic mix, and what the person does not do (an opened jaw, closed
lower lids) stays in the prior.  So an expression's family also gets the generic low-level
tables its generic table is made of, with their amplitudes found by decomposing the generic
table on the fitted neutral (:func:`decompose`); :func:`adt_synthesis.prior_fit.fit_prior`
then starts once from the generic table and once from that decomposition, and the
amplitudes may move each low-level part between none of it and twice the generic share.
A one-way part without related tables (joy's cheek lifts) also comes as its wider copy
(:mod:`adt_synthesis.prior_widen`).  Where a part duplicates a member of the family (viseme
aa's jaw is aa itself) the rest only correct the composite, by up to their share either way.
"""

from __future__ import annotations

import numpy as np

from adt_synthesis.intervals import evaluate_piecewise
from adt_synthesis.prior_patterns import (RELATED_OVERLAP, band_weights, face_mesh, fits, overlap, pattern,
                                         related_members)
from headmodel.adt import fapu_scale
from types import SimpleNamespace

__all__ = ["decompose", "components", "add_parts", "MIN_SHARE", "CORRECTION_MIN_SHARE", "INSIDE", "SHARE_REACH",
           "PART_BANDS"]

# a low-level table is a candidate when this fraction of its motion (squared, at its top
# border) lies on the composite table's vertices: the parts of joy are lip, cheek and lid
# tables, not the brows that only touch its rim.  The generic tables' fractions: joy's parts
# 0.962-1, the brows 0.134 and under; aa's 0.914-1, then 0.814.  Over five synthetic subjects
# (docs/tuning_constants_adt.md) 0.8 changed nothing and 1.0, which drops the largest parts
# too, made 17 of 20 joy and aa captures worse
INSIDE = 0.9
# ... and a part when its motion in the decomposition is at least this fraction of the
# composite's (squared norms).  Parts that replace the composite (joy's) must be its main
# ones: the small ones (lower_t_midlip and thrust_jaw in joy, 0.02-0.38 %, the large ones
# from 0.85 %) mostly patch the generic tables' interpolation, and in the fit they trade
# against the large ones (over five synthetic subjects, docs/tuning_constants_adt.md, with
# them joy's fit ended 1.0-6.1 % worse than its start, refused, and 9 of 10 joy captures
# 0.11-1.13 mm less accurate).  Parts that only correct a composite which stays in the
# family (aa's lips, its jaw being aa itself) may be small: aa's lip parts are 0.031-0.034 %
# of it (dropped, at 0.0004: within +-0.023 mm either way, so the value rests on keeping them)
MIN_SHARE = 0.005
CORRECTION_MIN_SHARE = 0.0002
# each part's amplitude may go from none of its generic share to this multiple of it
SHARE_REACH = 2.0


def _motion(m, a: float, n: int, scale: float) -> np.ndarray:
    """(n, 3) motion of a Face table mesh m at amplitude a (FAP units, ``scale`` mm per unit)."""
    out = np.zeros((n, 3))
    out[m.vertices] = evaluate_piecewise([a], m.borders, m.displacements, scale)[0]
    return out


def _local(m, sub: np.ndarray):
    """The table mesh m with its vertices renumbered into ``sub`` (sorted, holding them)."""

    return SimpleNamespace(vertices=np.searchsorted(sub, m.vertices), borders=m.borders,
                           displacements=m.displacements)


def decompose(target: np.ndarray, parts: list, n: int, *, steps: int = 12, damping: float = 1e-6) -> np.ndarray:
    """Amplitudes (K,) of the low-level tables ``parts`` [(mesh, mm per unit)] whose summed
    motion comes closest to ``target`` (n, 3) (least squares over the vertices, inside each
    table's borders, Gauss-Newton with central-difference slopes: the jaw and the lids are
    arcs, not straight lines)."""
    x = np.zeros(len(parts))
    lo = np.array([float(m.borders[0]) for m, _ in parts])
    hi = np.array([float(m.borders[-1]) for m, _ in parts])
    for _ in range(steps):
        # one-sided tables have no slope below 0: start their slope on the positive side
        at = np.where((x == 0) & (lo >= 0), 0.5, x)
        r = target - sum(_motion(m, a, n, s) for (m, s), a in zip(parts, x))
        J = np.stack([(_motion(m, a + 0.5, n, s) - _motion(m, a - 0.5, n, s)).ravel()
                      for (m, s), a in zip(parts, at)], axis=1)
        H = J.T @ J
        H += damping * np.diag(np.diag(H) + 1e-12)
        x = np.clip(x + np.linalg.solve(H, J.T @ r.ravel()), lo, hi)
    return x


def components(generic, table, own, n: int, amplitude: float, fapu: dict,
               min_share: float = MIN_SHARE) -> list[tuple]:
    """The low-level parts of a composite (FAP 1 or 2) generic ``table`` (its Face mesh
    ``own``) at ``amplitude``: [(table, mesh, amplitude of the part, (lo, hi) bounds, share)].

    n : vertices of the Face; fapu : the fitted model's FAPU (the tables are per FAP unit).
    Candidates are the low-level Face tables lying mostly (INSIDE) on the composite's
    vertices; the parts are those carrying at least ``min_share`` of its motion once the
    composite is decomposed into them (:func:`decompose`).  Bounds: from 0 to SHARE_REACH x
    the part's amplitude, inside its table's borders."""

    if table.fap not in (1, 2) or own is None or len(own.vertices) == 0:
        return []
    on = np.zeros(n, bool)
    on[own.vertices] = True
    cands = []
    for t in generic.tables:
        m = face_mesh(t)
        if t.fap < 3 or m is None or len(m.vertices) == 0 or not fits(m, n):
            continue
        e = (pattern(m, n) ** 2).sum(axis=1)
        if e.sum() > 0 and e[on].sum() >= INSIDE * e.sum():
            cands.append((t, m, fapu_scale(fapu, t.fap)))
    if not cands:
        return []
    # on the vertices any of them moves only (a few thousand of the Face's): no motion
    # elsewhere, the same least squares, 6x faster
    sub = np.unique(np.concatenate([own.vertices] + [m.vertices for _, m, _ in cands]))
    local = [(_local(m, sub), s) for _, m, s in cands]
    target = _motion(_local(own, sub), amplitude, len(sub), fapu_scale(fapu, table.fap))
    x = decompose(target, local, len(sub))
    total = max(float((target ** 2).sum()), 1e-12)
    out = []
    for (t, m, s), (ml, _), a in zip(cands, local, x):
        share = float((_motion(ml, a, len(sub), s) ** 2).sum()) / total
        if a != 0 and share >= min_share:
            bound = sorted((0.0, SHARE_REACH * float(a)))
            out.append((t, m, float(a), (max(bound[0], float(m.borders[0])), min(bound[1], float(m.borders[-1]))),
                        share))
    return out


# bands per part (:func:`adt_synthesis.prior_fit._bands`): one, the part's amplitude
PART_BANDS = 1


def add_parts(prior, generic, table, own, amplitude: float, fapu: dict, members: list) -> None:
    """Append the low-level parts of a composite ``table`` (:func:`components`) to
    ``prior`` (a MotionPrior, changed in place) at amplitude 0, with their bounds in
    ``prior.limits`` and ``prior.parts`` the start from the decomposition (the captured
    parameter's own bands at 0, the other members at their x0), plus the wider copies of
    the one-way parts without related tables.  Tables in ``members`` (already in the
    family) are skipped.  Nothing happens for a low-level table."""

    n = len(prior.base)
    # a part moving the family's vertices the way a member does (open_jaw in viseme aa)
    # adds no freedom, only an ill-conditioned pair: left out, as in the related members
    have = [pattern(face_mesh(t), n) for t in members]
    found = [p for p in components(generic, table, own, n, amplitude, fapu, CORRECTION_MIN_SHARE)
             if not any(p[0] is t for t in members)]
    parts = [p for p in found if all(abs(overlap(q, pattern(p[1], n))) < RELATED_OVERLAP for q in have)]
    complete = len(parts) == len(found)
    if complete:                      # the parts replace the composite: its main ones only
        parts = [p for p in parts if p[4] >= MIN_SHARE]
    if not parts:
        return
    start = list(prior.x0)
    start[:prior.own] = [0.0] * prior.own
    x0 = list(prior.x0)
    at = []                           # member index of each part's first band
    for t, m, a, (lo, hi), _ in parts:
        at.append(len(prior.tables))
        for h in band_weights(m, PART_BANDS):
            _append(prior, x0, start, (m.borders, m.vertices, m.displacements * h[:, None, None],
                                       fapu_scale(fapu, t.fap)), t.name, (lo, hi), a)
    if complete:
        from adt_synthesis.prior_widen import widened

        for t, m, a, (lo, hi), _ in parts:
            # a wider copy of the parts a capture of their own would take one for (a lone
            # table, :func:`adt_synthesis.prior_widen.add_wide`) moving one way only (a
            # lift, not a lid that also opens): joy's cheek lifts.  On synth_0005 joy
            # 21/42/63 0.57/1.20/1.89 -> 0.56/0.97/1.43 mm; with the lids' copies too
            # 0.64 (refused)/0.99/1.63
            if m.borders[0] < 0 or len(related_members(generic, t, m, n)) > 1:
                continue
            vw, Dw = widened(m.borders, m.vertices, m.displacements, prior.base)
            _append(prior, x0, start, (m.borders, vw, Dw, fapu_scale(fapu, t.fap)), t.name + "_wide", (lo, hi), 0.0)
    prior.x0 = np.asarray(x0, float)
    prior.parts = np.asarray(start, float)
    if not complete:
        # without the duplicates the parts no longer add up to the composite: then they
        # correct it (from 0, by up to their share either way: none to twice of it in
        # all), and the composite is not started from them
        prior.parts = None
        for (t, m, a, _, _), i in zip(parts, at):
            lo, hi = sorted((-float(a), float(a)))
            for j in range(i, i + PART_BANDS):
                prior.limits[j] = (max(lo, float(m.borders[0])), min(hi, float(m.borders[-1])))


def _append(prior, x0: list, start: list, member: tuple, name: str, bounds: tuple, start_value: float) -> None:
    """One more member (borders, vertices, displacements, mm per unit) of ``prior`` at
    amplitude 0 (x0), bounded to ``bounds``, starting at ``start_value`` in the parts' start."""
    prior.limits[len(prior.tables)] = bounds
    prior.tables.append(member)
    prior.names.append(name)
    x0.append(0.0)
    start.append(start_value)
