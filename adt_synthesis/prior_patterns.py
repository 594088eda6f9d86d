"""How alike two generic tables move: a table's Face mesh, its motion pattern and bands, the cosine of
two patterns, and the family of low-level tables moving the same vertices another way.  A leaf
that the prior's fit, its composite parts and its wider copy all read."""

from __future__ import annotations


import numpy as np

__all__ = ["RELATED_OVERLAP", "BANDS", "related_members", "band_weights", "face_mesh", "fits", "pattern",
           "overlap"]

from adt_synthesis.intervals import evaluate_piecewise


# a generic table joins the family when its motion pattern is this similar to the captured
# one's on the captured one's vertices (cosine of the magnitude patterns; measured on the
# generic head: thrust/shift_jaw 0.99 with open_jaw, push_b_lip 0.99 with raise_b_midlip,
# the lip-corner tables 0.92-0.97 with each other, nothing else above 0.6) and its motion
# vectors are not (the cosine of the vector fields stays below it)
RELATED_OVERLAP = 0.9


# every member split into this many bands by its share of its largest motion (:func:`band_weights`):
# the jaw and viseme aa need them to bend.  Over five synthetic subjects (docs/tuning_constants_adt.md,
# BANDS) one band made 21 of 90 captures worse (the jaw 540 and aa on every subject, one wide jaw
# by 3 mm) and 11 better; two split 16 better / 16 worse
BANDS = 3


def related_members(generic, table, own, n: int) -> list[tuple]:
    """[(table, Face mesh)]: ``table`` (its Face mesh ``own``) and the generic low-level
    tables moving the same vertices (magnitude patterns RELATED_OVERLAP alike over n
    vertices) in another direction."""
    members = [(table, own)]
    mine = pattern(own, n)
    patterns = [mine]
    for t in generic.tables:
        m = face_mesh(t)
        if t.fap < 3 or t is table or m is None or not fits(m, n):
            continue
        other = pattern(m, n)
        # same vertices, another direction: a duplicate (the outer-lip twin of a lip
        # FAP) adds no freedom, only an ill-conditioned pair
        if (overlap(np.linalg.norm(mine, axis=1), np.linalg.norm(other, axis=1)) >= RELATED_OVERLAP
                and all(abs(overlap(p, other)) < RELATED_OVERLAP for p in patterns)):
            members.append((t, m))
            patterns.append(other)
    return members


def band_weights(m, n: int) -> list[np.ndarray]:
    """n partition-of-unity weights (M,) over a table's vertices by their share of its
    largest motion (hats centred at 0, 1/(n-1), .. 1): with one amplitude per band the fit
    can make the skin follow more or less of the motion than the generic head's (how far
    the cheeks go with the jaw), not only scale all of it."""
    if n <= 1:
        return [np.ones(len(m.vertices))]
    t = np.linalg.norm(pattern(m, int(m.vertices.max()) + 1)[m.vertices], axis=1)
    t = t / max(t.max(), 1e-12)
    return [np.clip(1.0 - np.abs(t - k / (n - 1)) * (n - 1), 0.0, None) for k in range(n)]


def face_mesh(table):
    if table is None:
        return None
    return next((m for m in table.meshes if m.node == "Face"), None)


def fits(m, n: int) -> bool:
    return len(m.vertices) == 0 or int(m.vertices.max()) < n


def pattern(m, n: int) -> np.ndarray:
    """(n, 3) motion at the table's outermost positive (else negative) border."""
    top = m.borders[-1] if m.borders[-1] > 0 else m.borders[0]
    w = np.zeros((n, 3))
    w[m.vertices] = evaluate_piecewise([top], m.borders, m.displacements, 1.0)[0]
    return w


def overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Cosine of two patterns ((n,) magnitudes or (n, 3) motions) on the first one's support."""
    s = np.abs(a.reshape(len(a), -1)).sum(axis=1) > 0
    na, nb = np.linalg.norm(a[s]), np.linalg.norm(b[s])
    return float((a[s] * b[s]).sum() / (na * nb)) if na > 0 and nb > 0 else 0.0
