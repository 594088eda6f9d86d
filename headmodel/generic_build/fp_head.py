"""Feature points off the face proper: ears (10.x), teeth (9.8-9.11), tongue (6.x),
hairline and skull (11.x), and the pupils (3.5/3.6) on the eyeballs."""

from __future__ import annotations

import numpy as np

from headmodel.feature_points import FeaturePoint

__all__ = ["ear_points", "teeth_points", "tongue_points", "skull_points", "pupil_points"]


def ear_points(P: np.ndarray, ear: np.ndarray, base: list[int], mirror: np.ndarray) -> dict[str, FeaturePoint]:
    """Left ear from its vertices ``ear`` and base loop; right ear mirrored.

    10.1 top (max y), 10.3 back (min z), 10.5 lobe bottom (min y) of the ear; 10.9 / 10.7
    the base loop's highest / lowest vertex (where the helix root and the lobe meet the face).
    """
    ear = np.asarray(ear)
    b = np.asarray(base)
    left = {"10.1": ear[np.argmax(P[ear, 1])], "10.3": ear[np.argmin(P[ear, 2])],
            "10.5": ear[np.argmin(P[ear, 1])], "10.9": b[np.argmax(P[b, 1])],
            "10.7": b[np.argmin(P[b, 1])]}
    out = {}
    for lab, v in left.items():
        num = int(lab.split(".")[1])
        out[lab] = FeaturePoint("Face", vertex=int(v))
        out[f"10.{num + 1}"] = FeaturePoint("Face", vertex=int(mirror[v]))
    return out


def _front_midline(P: np.ndarray, width: float = 2.5) -> np.ndarray:
    """Vertices of a helper mesh near x = 0 on its front (z above the median)."""
    m = (np.abs(P[:, 0]) < width) & (P[:, 2] > np.median(P[:, 2]))
    return np.flatnonzero(m)


def teeth_points(upper: np.ndarray, lower: np.ndarray) -> dict[str, FeaturePoint]:
    """9.8/9.10 top/bottom of the upper incisors, 9.11/9.9 top/bottom of the lower ones,
    on the front midline of each teeth mesh (points (n, 3))."""
    u, lo = _front_midline(upper), _front_midline(lower)
    return {"9.8": FeaturePoint("UpperTeeth", vertex=int(u[np.argmax(upper[u, 1])])),
            "9.10": FeaturePoint("UpperTeeth", vertex=int(u[np.argmin(upper[u, 1])])),
            "9.11": FeaturePoint("LowerTeeth", vertex=int(lo[np.argmax(lower[lo, 1])])),
            "9.9": FeaturePoint("LowerTeeth", vertex=int(lo[np.argmin(lower[lo, 1])]))}


def tongue_points(T: np.ndarray, mirror: np.ndarray) -> dict[str, FeaturePoint]:
    """6.1 tip (max z), 6.2 top of the midline a third of the way back, 6.3/6.4 the widest
    points (max/min x) of the front half.  T (n, 3) tongue points."""
    mid = np.flatnonzero(np.abs(T[:, 0]) < 1e-6)
    tip = mid[np.argmax(T[mid, 2])]
    length = T[tip, 2] - T[:, 2].min()
    zc = T[tip, 2] - length / 3.0
    near = mid[np.abs(T[mid, 2] - zc) < 0.2 * length]
    body = near[np.argmax(T[near, 1])]
    front = np.flatnonzero(T[:, 2] > T[tip, 2] - length / 2.0)
    left = front[np.argmax(T[front, 0])]
    right = int(mirror[left]) if mirror[left] >= 0 else int(front[np.argmin(T[front, 0])])
    return {"6.1": FeaturePoint("Tongue", vertex=int(tip)), "6.2": FeaturePoint("Tongue", vertex=int(body)),
            "6.3": FeaturePoint("Tongue", vertex=int(left)), "6.4": FeaturePoint("Tongue", vertex=right)}


def skull_points(P: np.ndarray, scalp: np.ndarray, cap_of_face: np.ndarray, y_spine: float,
                 mirror: np.ndarray) -> dict[str, FeaturePoint]:
    """11.1-11.3 on the hairline (the scalp's front border), 11.4 top of the skull (max y of
    the midline), 11.5 the Hair cap vertex over 11.4, 11.6 back of the skull (min z of the
    midline above the top of the spine)."""
    mid = np.flatnonzero(np.abs(P[:, 0]) < 1e-6)
    top = mid[np.argmax(P[mid, 1])]
    back = mid[P[mid, 1] > y_spine]
    back = back[np.argmin(P[back, 2])]
    front_scalp = mid[scalp[mid] & (P[mid, 2] > P[top, 2])]
    tri = front_scalp[np.argmin(P[front_scalp, 1])]
    # temple borders: the hairline's front-most lateral bend, the lowest scalp vertex
    # of the front (z above the eyes' plane) between 25 and 45 mm off the midline
    side = np.flatnonzero(scalp & (P[:, 0] > 25) & (P[:, 0] < 45) & (P[:, 2] > P[tri, 2] - 45))
    temple = side[np.argmin(P[side, 1])]
    hv = np.searchsorted(cap_of_face, top)
    if hv >= len(cap_of_face) or cap_of_face[hv] != top:
        raise ValueError("the top of the skull is not under the Hair cap")
    return {"11.1": FeaturePoint("Face", vertex=int(tri)), "11.3": FeaturePoint("Face", vertex=int(temple)),
            "11.2": FeaturePoint("Face", vertex=int(mirror[temple])), "11.4": FeaturePoint("Face", vertex=int(top)),
            "11.5": FeaturePoint("Hair", vertex=int(hv)), "11.6": FeaturePoint("Face", vertex=int(back))}


def pupil_points(eyes) -> dict[str, FeaturePoint]:
    """3.5 / 3.6: the iris centre of the texture on each eyeball (its pupil), as triangle + bary."""
    out = {}
    for lab, side, node in (("3.5", "left", "LeftEye"), ("3.6", "right", "RightEye")):
        e = eyes[side]
        out[lab] = FeaturePoint(node, triangle=int(e.pupil_tri), bary=tuple(float(b) for b in e.pupil_bary))
    return out
