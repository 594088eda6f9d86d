"""Edge loops of the hm08 head that anatomy is read from (all on the Face, local ids).

hm08 is laid out in concentric quad rings around the mouth, each eye and each ear, so
these features are found as closed edge loops through a vertex picked geometrically:

* mouth: rings through the front-midline vertices of the mouth region; the *contact loop*
  (inner lip contour, where the lips meet) is the ring with the smallest opening on the
  midline; the *vermilion loop* is the outer ring whose midline profile bends most (the
  vermilion border of the upper lip is a ridge, the white roll, where the profile turns
  from the lip to the philtrum);
* eyes: rings through the vertices above and below the eye centre; the lid *margin* is the
  innermost ring lying wholly outside the eyeball sphere (the next one tucks under the
  eyeball);
* ears: rings through the ear's lateral vertices; the ear *base* is the outermost closed
  ring (beyond it the loops run into poles on the scalp).
"""

from __future__ import annotations

import numpy as np

from .topology import edge_faces, trace_edge_loop, vertex_neighbours

__all__ = ["rings_through", "mouth_loops", "eye_margin", "ear_base", "mirror_map"]


def rings_through(faces: np.ndarray, points: np.ndarray, seeds, axis: int = 0) -> list[list[int]]:
    """Distinct closed loops leaving each seed along its edge most aligned with ``axis``."""
    nb, ef = vertex_neighbours(faces), edge_faces(faces)
    out, seen = [], set()
    for v in seeds:
        ns = sorted(nb[int(v)])
        d = points[ns] - points[int(v)]
        n = ns[int(np.argmax(np.abs(d[:, axis]) / np.linalg.norm(d, axis=1)))]
        loop = trace_edge_loop(faces, int(v), n, ef=ef, nb=nb)
        if loop is not None and frozenset(loop) not in seen:
            seen.add(frozenset(loop))
            out.append(loop)
    return out


def _midline(points, loop):
    """(upper, lower) vertex of a mouth ring on x = 0."""
    L = np.asarray(loop)
    m = L[np.abs(points[L, 0]) < 1e-6]
    if len(m) != 2:
        raise ValueError("mouth ring does not cross the midline twice")
    m = m[np.argsort(-points[m, 1])]
    return int(m[0]), int(m[1])


def mouth_loops(points: np.ndarray, faces: np.ndarray, mouth_y: tuple[float, float],
                min_z: float) -> dict[str, list[int]]:
    """{"contact": loop, "vermilion": loop, "rings": outer rings from contact outwards}.

    mouth_y: (low, high) y range of the lips on the midline; min_z: lips lie in front of it.
    """
    vs = np.flatnonzero((np.abs(points[:, 0]) < 1e-6) & (points[:, 1] > mouth_y[0])
                        & (points[:, 1] < mouth_y[1]) & (points[:, 2] > min_z))
    rings = [r for r in rings_through(faces, points, vs) if np.abs(points[r, 0]).max() < 45]
    mids = [_midline(points, r) for r in rings]
    gap = np.array([points[u, 1] - points[lo, 1] for u, lo in mids])
    front = np.array([points[u, 2] + points[lo, 2] for u, lo in mids])
    # the contact loop: the narrowest opening among the front rings (the inner rings of
    # the mouth bag are as narrow but lie behind)
    cand = np.flatnonzero(front > np.median(front))
    contact = int(cand[np.argmin(gap[cand])])
    # outer rings: those whose midline vertices are further from the contact line, in order
    outer = [i for i in range(len(rings)) if front[i] > np.median(front) and gap[i] > gap[contact]]
    outer.sort(key=lambda i: gap[i])
    chain = [contact] + outer
    ups = np.array([points[mids[i][0]] for i in chain])
    # profile bend at each upper midline vertex (angle between successive segments)
    a, b = ups[1:-1] - ups[:-2], ups[2:] - ups[1:-1]
    cosang = (a * b).sum(1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    bend = np.arccos(np.clip(cosang, -1, 1))
    # only rings above the most protruding upper-lip point qualify (the border lies above it)
    top = int(np.argmax(ups[:, 2]))
    k = top + int(np.argmax(bend[max(top - 1, 0):])) + (1 if top == 0 else 0)
    k = max(k, top)
    return {"contact": rings[contact], "vermilion": rings[chain[k]],
            "rings": [rings[i] for i in chain]}


def eye_margin(points: np.ndarray, faces: np.ndarray, centre: np.ndarray, radius: float) -> list[int]:
    """The lid margin loop of the eye whose eyeball is centred at ``centre`` (3,), radius mm."""
    vs = np.flatnonzero((np.abs(points[:, 0] - centre[0]) < 2.5) & (np.abs(points[:, 1] - centre[1]) < 15)
                        & (points[:, 2] > centre[2]))
    rings = rings_through(faces, points, vs)
    outside = []
    for r in rings:
        d = np.linalg.norm(points[r] - centre, axis=1)
        front = points[r, 2] > centre[2] + 5
        if d.min() > radius and front.all():
            outside.append((float(np.ptp(points[r, 1])), r))
    if not outside:
        raise ValueError("no eyelid margin loop found")
    return min(outside, key=lambda t: t[0])[1]


def ear_base(points: np.ndarray, faces: np.ndarray, side: float, box) -> list[int]:
    """The ear's base loop: the largest closed loop of ring vertices inside ``box``.

    side: +1 for the left ear (x > 0), -1 for the right; box = ((y0, y1), (z0, z1), x_min)
    with x_min the least |x| of the ear.
    """
    (y0, y1), (z0, z1), xmin = box
    vs = np.flatnonzero((side * points[:, 0] > xmin) & (points[:, 1] > y0) & (points[:, 1] < y1)
                        & (points[:, 2] > z0) & (points[:, 2] < z1))
    nb, ef = vertex_neighbours(faces), edge_faces(faces)
    seen, rings = set(), []
    for v in vs:
        for n in sorted(nb[int(v)]):
            loop = trace_edge_loop(faces, int(v), n, max_len=200, ef=ef, nb=nb)
            if loop is None or frozenset(loop) in seen:
                continue
            seen.add(frozenset(loop))
            if (side * points[loop, 0]).min() > xmin - 10:
                rings.append(loop)
    if not rings:
        raise ValueError("no ear loop found")
    return max(rings, key=lambda r: float(np.ptp(points[r, 1])))


def mirror_map(points: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """(V,) int64 index of each vertex's mirror image (x -> -x), -1 where none within tol."""
    from scipy.spatial import cKDTree

    d, j = cKDTree(points).query(points * [-1.0, 1.0, 1.0])
    return np.where(d < tol, j, -1).astype(np.int64)
