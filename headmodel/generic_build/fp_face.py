"""Feature points on the Face: mouth, chin, nose, eyes, brows, cheeks (mpeg4-fba.md 2).

Each rule reads geometry: an anatomy loop (anatomy.py), an extreme of the surface, or a
ray cast along -z onto the skin at a position measured from other feature points.  Left
points (+x) are found, and right points are their mirror images through hm08's exact
symmetry (mirror vertex, or a ray at the mirrored position).
"""

from __future__ import annotations

import numpy as np

from headmodel.feature_points import FeaturePoint

from .lips import contact_halves
from .neutral import RayScene

__all__ = ["FaceContext", "mouth_points", "nose_points", "eye_points", "brow_cheek_points", "chin_points"]


class FaceContext:
    """Face points (V, 3), quads (F, 4), triangles (2F, 3) as IndexedFaceSet.triangles(),
    the mirror map (V,) and a ray scene holding the Face and both eyeballs."""

    def __init__(self, points, faces, tris, mirror, eyes):
        self.P, self.F, self.T, self.mirror = points, faces, tris, mirror
        meshes = {"Face": (points, tris)}
        for side, e in eyes.items():
            from .parts import quad_tris
            meshes[f"eye-{side}"] = (e.points, quad_tris(e.faces))
        self.rays = RayScene(meshes)
        self.eyes = eyes

    def vertex(self, v: int) -> FeaturePoint:
        return FeaturePoint("Face", vertex=int(v))

    def mirrored(self, fp: FeaturePoint) -> FeaturePoint:
        if fp.vertex is not None:
            return FeaturePoint("Face", vertex=int(self.mirror[fp.vertex]))
        x = self.position(fp) * [-1.0, 1.0, 1.0]
        return self.skin_at(x[0], x[1], z_near=x[2])

    def position(self, fp: FeaturePoint) -> np.ndarray:
        if fp.vertex is not None:
            return self.P[fp.vertex]
        return np.asarray(fp.bary) @ self.P[self.T[fp.triangle]]

    def skin_at(self, x: float, y: float, z_near: float | None = None) -> FeaturePoint:
        """The Face point seen from the front at (x, y): first hit of a ray along -z.

        With z_near, the ray starts 3 mm in front of it (for points behind other skin)."""
        z0 = (self.P[:, 2].max() + 50.0) if z_near is None else z_near + 3.0
        names, t, tri, uv = self.rays.first_hit(np.array([[x, y, z0]]), np.array([[0.0, 0.0, -1.0]]))
        if names[0] != "Face":
            raise ValueError(f"no skin in front at x={x:.1f} y={y:.1f}")
        u, v = uv[0]
        return FeaturePoint("Face", triangle=int(tri[0]), bary=(1.0 - u - v, float(u), float(v)))

    def skin_from_side(self, y: float, z: float, side: float = 1.0) -> FeaturePoint:
        """The Face point seen from the side (+x for side=1) at height y, depth z."""
        x0 = side * (np.abs(self.P[:, 0]).max() + 50.0)
        names, t, tri, uv = self.rays.first_hit(np.array([[x0, y, z]]), np.array([[-side, 0.0, 0.0]]))
        if names[0] != "Face":
            raise ValueError(f"no skin seen from the side at y={y:.1f} z={z:.1f}")
        u, v = uv[0]
        return FeaturePoint("Face", triangle=int(tri[0]), bary=(1.0 - u - v, float(u), float(v)))

    def midline(self, mask=None) -> np.ndarray:
        m = np.abs(self.P[:, 0]) < 1e-6
        return np.flatnonzero(m if mask is None else m & mask)


def _along(P, half, frac_from_mid):
    """Vertex of a lip half nearest to the fraction of the way from the midline to its corner."""
    xs = P[half, 0]
    xmax = xs.max()
    return half[int(np.argmin(np.abs(xs - frac_from_mid * xmax)))]


def mouth_points(c: FaceContext, contact, vermilion) -> dict[str, FeaturePoint]:
    """Inner lip contour 2.2-2.9 on the contact loop, outer contour 8.1-8.10 on the vermilion loop."""
    P = c.P
    out = {}
    # the vermilion border is open even with closed lips, so its halves settle which
    # contact half is the upper lip's
    vu, vl, vcl, _ = contact_halves(P, vermilion)
    up, lo, cl, _ = contact_halves(P, contact, c.F, vu)
    for (upper, lower, corner), (mid_u, mid_l, c_l, half_u, half_l) in (
            ((up, lo, cl), ("2.2", "2.3", "2.4", "2.6", "2.8")),
            ((vu, vl, vcl), ("8.1", "8.2", "8.3", "8.5", "8.7"))):
        out[mid_u] = c.vertex(min(upper, key=lambda v: abs(P[v, 0])))
        out[mid_l] = c.vertex(min(lower, key=lambda v: abs(P[v, 0])))
        out[c_l] = c.vertex(corner)
        out[half_u] = c.vertex(_along(P, [v for v in upper if P[v, 0] >= -1e-6], 0.5))
        out[half_l] = c.vertex(_along(P, [v for v in lower if P[v, 0] >= -1e-6], 0.5))
    # Cupid's bow peak: the highest vertex of the upper vermilion loop off the midline
    side = [v for v in vu if 1.0 < P[v, 0] < 0.6 * P[vcl, 0]]
    out["8.10"] = c.vertex(max(side, key=lambda v: P[v, 1]))
    for l, r in (("2.4", "2.5"), ("2.6", "2.7"), ("2.8", "2.9"), ("8.3", "8.4"), ("8.5", "8.6"),
                 ("8.7", "8.8"), ("8.10", "8.9")):
        out[r] = c.mirrored(out[l])
    return out


def chin_points(c: FaceContext, fp: dict) -> dict[str, FeaturePoint]:
    """2.1 menton, 2.10 pogonion, 2.11/2.12 chin corners, 2.13/2.14 jaw angles (needs 10.5)."""
    P = c.P
    y82 = c.position(fp["8.2"])[1]
    z82 = c.position(fp["8.2"])[2]
    mid = c.midline((P[:, 1] < y82) & (P[:, 2] > z82 - 45))
    prof = mid[np.argsort(-P[mid, 1])]
    # pogonion: the most anterior midline point below the labiomental fold (the fold is the
    # deepest point under the lower lip)
    fold_i = int(np.argmin(P[prof[:12], 2]))
    below = prof[fold_i:]
    pog = below[int(np.argmax(P[below, 2]))]
    # menton: the lowest midline point of the chin, where the profile under the chin
    # turns from going down to going back (max of y-curvature: lowest point in front of the neck)
    under = prof[(P[prof, 2] > P[pog, 2] - 30)]
    men = under[int(np.argmin(P[under, 1]))]
    out = {"2.10": c.vertex(pog), "2.1": c.vertex(men)}
    ym, yp = P[men, 1], P[pog, 1]
    mw = c.position(fp["8.3"])[0]
    out["2.11"] = c.skin_at(0.6 * mw, 0.5 * (ym + yp))
    # jaw angle (gonion): seen from the side, below the ear lobe (10.5) a little in front of
    # it, at the height of the mouth corners less 10 mm (the mandible's angle sits about
    # there on an adult in the neutral pose)
    lobe = c.position(fp["10.5"])
    out["2.13"] = c.skin_from_side(c.position(fp["8.3"])[1] - 10.0, lobe[2] + 3.0)
    out["2.12"] = c.mirrored(out["2.11"])
    out["2.14"] = c.mirrored(out["2.13"])
    return out


def nose_points(c: FaceContext, fp: dict, nose_mask: np.ndarray) -> dict[str, FeaturePoint]:
    """9.1-9.7, 9.12-9.15 on the nose (9.3 tip: max z of the midline)."""
    P = c.P
    mid = c.midline()
    tip = mid[int(np.argmax(P[mid, 2]))]
    y81 = c.position(fp["8.1"])[1]
    # subnasale 9.15: the corner of the midline profile between the tip and 8.1 (the point
    # farthest from the chord tip-8.1, on the concave side)
    seg = mid[(P[mid, 1] < P[tip, 1]) & (P[mid, 1] > y81) & (P[mid, 2] > c.position(fp["8.1"])[2] - 15)]
    a, b = P[tip, 1:], c.position(fp["8.1"])[1:]
    d = b - a
    dist = ((P[seg, 1:] - a) @ np.array([-d[1], d[0]])) / np.linalg.norm(d)
    sn = seg[int(np.argmax(np.abs(dist)))]
    # nose bridge profile: the deepest midline point between the eyes (sellion) and the tip
    ye = c.eyes["left"].centre[1]
    bridge = mid[(P[mid, 1] > P[tip, 1]) & (P[mid, 1] < ye + 25) & (P[mid, 2] > P[tip, 2] - 40)]
    sellion = bridge[int(np.argmin(P[bridge, 2]))]
    # 9.12 nose bump (rhinion, the lower end of the nasal bones): hm08's bridge is straight,
    # so take the midline profile 55 % of the way down from the sellion to the tip
    yb = P[sellion, 1] + 0.55 * (P[tip, 1] - P[sellion, 1])
    ridge = bridge[np.abs(P[bridge, 1] - yb) < 3.0]
    bump = ridge[int(np.argmin(np.abs(P[ridge, 1] - yb) - 0.01 * P[ridge, 2]))]
    out = {"9.3": c.vertex(tip), "9.15": c.vertex(sn), "9.12": c.vertex(bump)}
    # nostril border 9.1: the most lateral nose vertex (ala) between 9.15 and the tip
    ala = np.flatnonzero(nose_mask & (P[:, 0] > 0) & (P[:, 1] > P[sn, 1] - 2) & (P[:, 1] < P[tip, 1] + 2))
    al = ala[int(np.argmax(P[ala, 0]))]
    out["9.1"] = c.vertex(al)
    # bottom left edge 9.5: the alar base, where the wing meets the upper lip: the skin seen
    # from the front at the subnasale's height, 75 % of the way out to the ala
    out["9.5"] = c.skin_at(0.75 * P[al, 0], P[sn, 1] + 1.0)
    # nose bone edges: the bridge's side walls at the sellion (9.7) and bump (9.13) heights,
    # where the side wall of the nose is steepest (x where the surface turns to the cheek)
    for lab, yv in (("9.7", P[sellion, 1]), ("9.13", P[bump, 1])):
        xs = np.linspace(0.5, 20.0, 80)
        z = np.array([c.position(c.skin_at(x, yv))[2] for x in xs])
        slope = -np.gradient(z, xs)
        out[lab] = c.skin_at(float(xs[int(np.argmax(slope))]), float(yv))
    for l, r in (("9.1", "9.2"), ("9.5", "9.4"), ("9.7", "9.6"), ("9.13", "9.14")):
        out[r] = c.mirrored(out[l])
    return out


def eye_points(c: FaceContext, margins: dict) -> dict[str, FeaturePoint]:
    """Lids 3.1-3.4 (where the lid meets the eyeball above/below the pupil), outer lids
    3.9/3.10/3.13/3.14, corners 3.7/3.8/3.11/3.12 (extreme x of the lid margin loop)."""
    P = c.P
    out = {}
    names = {"left": ("3.1", "3.3", "3.9", "3.13", "3.7", "3.11"),
             "right": ("3.2", "3.4", "3.10", "3.14", "3.12", "3.8")}
    for side, (up, lo, olo, oup, outer, inner) in names.items():
        e = c.eyes[side]
        px, py, pz = e.pupil
        ys = py + np.arange(0, 9.0, 0.005)
        for lab, sgn in ((up, 1.0), (lo, -1.0)):
            yy = py + sgn * (ys - py)
            o = np.c_[np.full_like(yy, px), yy, np.full_like(yy, pz + 60)]
            n, t, tri, uv = c.rays.first_hit(o, np.tile([0.0, 0.0, -1.0], (len(yy), 1)))
            k = next(i for i, nm in enumerate(n) if nm == "Face")
            u, v = uv[k]
            out[lab] = FeaturePoint("Face", triangle=int(tri[k]), bary=(1 - u - v, float(u), float(v)))
        L = np.asarray(margins[side])
        # outer (temporal) corner has the larger |x|
        sx = np.sign(e.centre[0])
        out[outer] = c.vertex(L[int(np.argmax(sx * P[L, 0]))])
        out[inner] = c.vertex(L[int(np.argmin(sx * P[L, 0]))])
        # outer lid contour: the upper lid's crease and the lower lid's lower border, 6 and
        # 5 mm from the lid edge at the pupil (hm08's lid rings crowd at the margin)
        out[oup] = c.skin_at(px, c.position(out[up])[1] + 6.0)
        out[olo] = c.skin_at(px, c.position(out[lo])[1] - 5.0)
    return out


def brow_cheek_points(c: FaceContext, fp: dict) -> dict[str, FeaturePoint]:
    """Eyebrows 4.1-4.6 and cheeks 5.1-5.4.

    hm08 has no eyebrow geometry, so the brow is placed where the texture paints it: an arc
    over the eye opening (inner end above the inner corner, peak above the outer iris edge,
    outer end past the outer corner) projected on the skin; cheeks: 5.3 on the cheek bone
    below the outer eye corner, 5.1 in the middle of the cheek at the nose-bottom level.
    """
    pos = lambda k: c.position(fp[k])
    e = c.eyes["left"]
    top = pos("3.1")[1]
    x_in, x_out = pos("3.11")[0], pos("3.7")[0]
    out = {"4.1": c.skin_at(x_in - 1.0, top + 10.0),
           "4.3": c.skin_at(e.pupil[0] + e.iris_radius, top + 14.0),
           "4.5": c.skin_at(x_out + 5.0, pos("3.7")[1] + 11.0),
           "5.3": c.skin_at(x_out - 4.0, pos("3.9")[1] - 12.0),
           "5.1": c.skin_at(0.5 * (e.pupil[0] + x_out) + 4.0, 0.5 * (pos("9.15")[1] + pos("8.3")[1]))}
    for l, r in (("4.1", "4.2"), ("4.3", "4.4"), ("4.5", "4.6"), ("5.1", "5.2"), ("5.3", "5.4")):
        out[r] = c.mirrored(out[l])
    return out
