"""The generic head fitted coarsely to a scan under one hypothesis of frame and size.

``CoarseHeadFit`` holds a scan's thinned points and their tree; ``fit`` runs a trimmed,
normal-compatible similarity ICP of the generic head's samples (``HeadTemplate``) from a
start (s, R, t): generic mm -> scan units; ``score`` is the share of the generic face (and,
at a lower weight, the rest of the head) landing on the scan; ``starts`` places the generic
in a frame.  ``fitting.scan.orientation`` runs it over all hypotheses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fitting.scan.profile_points import surface_samples

__all__ = ["HeadTemplate", "head_template", "similarity_from_pairs", "CoarseHeadFit"]


@dataclass
class HeadTemplate:
    """The generic head as the search sees it: samples G (n, 3) mm with normals Gn (n, 3),
    face (n,) bool (the generic's face region), nose (3,), crown_y, neck_y (lowest skin y),
    chin_y; the generic's model frame: y up, face along +z."""

    G: np.ndarray
    Gn: np.ndarray
    face: np.ndarray
    nose: np.ndarray
    crown_y: float
    neck_y: float
    chin_y: float


def head_template(V: np.ndarray, F: np.ndarray, face_mask: np.ndarray, nose: np.ndarray,
                  chin_y: float, *, n: int = 1200, seed: int = 0) -> HeadTemplate:
    """Template from the generic skin V (v, 3) mm, F (f, 3), its face region (v,) bool,
    nose tip (3,) and chin height: n area-uniform samples, face flags by nearest vertex."""
    from scipy.spatial import cKDTree

    G, Gn = surface_samples(V, F, n, seed)
    _, j = cKDTree(V).query(G)
    return HeadTemplate(G, Gn, np.asarray(face_mask, bool)[j], np.asarray(nose, float),
                        float(V[:, 1].max()), float(V[:, 1].min()), float(chin_y))


def similarity_from_pairs(src: np.ndarray, dst: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, R, t) least squares dst ~ s R src + t for paired (K, 3) arrays."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    X, Y = src - ms, dst - md
    U, S, Vt = np.linalg.svd(Y.T @ X)
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / max((X ** 2).sum(), 1e-12))
    return s, R, md - s * R @ ms


class CoarseHeadFit:
    """The generic head fitted coarsely to one scan: thinned points P (N, 3) and normals N (N, 3)
    in the scan's units, their tree, the template, the options (fitting.scan.orientation)."""

    def __init__(self, P, N, tpl: HeadTemplate, opts):
        from scipy.spatial import cKDTree

        self.P, self.N, self.tpl, self.opts = P, N, tpl, opts
        self.tree = cKDTree(P)
        rng = np.random.default_rng(1)
        # the screen's template: a third of the samples, half of them on the face
        face, rest = np.flatnonzero(tpl.face), np.flatnonzero(~tpl.face)
        m = opts.screen_template // 2
        self.screen_idx = np.r_[rng.choice(face, min(m, len(face)), replace=False),
                                rng.choice(rest, min(m, len(rest)), replace=False)]
        self.reverse_idx = rng.choice(len(P), min(len(P), 1500), replace=False)

    def fit(self, s, R, t, iterations, start_dist_mm=40.0, end_dist_mm=8.0, *, two_way=True):
        """Trimmed similarity ICP from (s, R, t) (generic mm -> scan units); the screen
        goes one way (generic -> scan) on a subset, the refinement both ways."""
        from scipy.spatial import cKDTree

        G, Gn = self.tpl.G, self.tpl.Gn
        if not two_way:
            G, Gn = G[self.screen_idx], Gn[self.screen_idx]
        for it in range(iterations):
            frac = it / max(iterations - 1, 1)
            dmax = s * (start_dist_mm * (end_dist_mm / start_dist_mm) ** frac)
            X, Xn = s * G @ R.T + t, Gn @ R.T
            d, j = self.tree.query(X, distance_upper_bound=dmax)
            ok = np.isfinite(d)
            ok[ok] &= np.einsum("ij,ij->i", Xn[ok], self.N[j[ok]]) > 0.3
            src, dst = G[ok], self.P[j[ok]]
            if two_way:  # scan -> generic, for the scan points inside the head's box
                Pr = self.P[self.reverse_idx]
                lo, hi = X.min(axis=0) - 10.0 * s, X.max(axis=0) + 10.0 * s
                inside = self.reverse_idx[np.all((Pr > lo) & (Pr < hi), axis=1)]
                d2, i2 = cKDTree(X).query(self.P[inside], distance_upper_bound=dmax)
                ok2 = np.isfinite(d2)
                ok2[ok2] &= np.einsum("ij,ij->i", Xn[i2[ok2]], self.N[inside[ok2]]) > 0.3
                src = np.vstack([src, G[i2[ok2]]])
                dst = np.vstack([dst, self.P[inside[ok2]]])
            if len(src) < 30:
                break
            s_new, R, t = similarity_from_pairs(src, dst)
            s = float(np.clip(s_new, 0.6 * s, 1.6 * s))  # one step never runs off in size
        return s, R, t

    def score(self, s, R, t, *, screen: bool = False) -> float:
        """Share of the generic's face samples within face_hit_mm of the scan (normals
        agreeing, weighted down with distance), plus ``rest_weight`` times the same share
        of its other samples: a face matched to a crown leaves the rest of the head in air."""
        tpl, o = self.tpl, self.opts
        G, Gn, face = tpl.G, tpl.Gn, tpl.face
        if screen:
            G, Gn, face = G[self.screen_idx], Gn[self.screen_idx], face[self.screen_idx]
        X, Xn = s * G @ R.T + t, Gn @ R.T
        d, j = self.tree.query(X, distance_upper_bound=s * o.face_hit_mm)
        ok = np.isfinite(d)
        ok[ok] &= np.einsum("ij,ij->i", Xn[ok], self.N[j[ok]]) > 0.5
        w = np.zeros(len(X))
        w[ok] = 1.0 - (d[ok] / (s * o.face_hit_mm)) ** 2
        return float(w[face].mean() + o.rest_weight * w[~face].mean()) / (1.0 + o.rest_weight)

    def starts(self, R, s):
        """Two placements (t (3,)) of the generic at rotation R, scale s."""
        tpl, P = self.tpl, self.P
        u, f, l = R[:, 1], R[:, 2], R[:, 0]
        h = P @ u
        top = np.percentile(h, 99.5)
        slab = P[h > top - s * 250.0]
        if len(slab) < 20:
            return []
        fr = slab @ f
        nose = slab[fr >= np.percentile(fr, 99.0)].mean(axis=0)
        lat = np.median(slab @ l)
        front = np.percentile(fr, 99.5)
        a = nose - s * R @ tpl.nose
        b = (u * (top - s * tpl.crown_y) + f * (front - s * tpl.nose[2])
             + l * (lat - s * tpl.nose[0]))
        return [a, b]
