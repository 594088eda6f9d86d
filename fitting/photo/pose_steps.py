"""The steps of :func:`fitting.photo.pose.initial_pose`: the generic head placed in the board
frame by a similarity (s, Rm, T) about the head axes the cameras give, first from the moments
of the painted centre lines, then by a chamfer fit of the projected grid to those lines.

A pose here is (s float, Rm (3, 3), T (3,)): a point p (model mm) of the generic head goes to
s (p - c0) (Rm R0)^T + T in the board frame, c0 the centroid of the grid samples and R0 the
head axes from the cameras (projection.head_rotation); Rm starts as the identity.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from fitting.photo.projection import (chain_samples, head_rotation, moments, outline_fit, outline_residual,
                                      sample_image, silhouette_pairs, visible)

__all__ = ["head_placement", "paint_moments", "match_moments", "paint_distances", "chamfer", "outline_offset_px",
           "outline_starts"]


@dataclass
class _HeadPlacement:
    """What every pose of the generic head is built from.

    cams {view: Camera}; V (n, 3), normals (n, 3) the generic Face; occluder (Vo (m, 3),
    Fo (f, 3)) the whole generic head; outline: initial_pose's (or None); R0 (3, 3) head axes
    -> board frame; samples (S, 3) float64 points along the painted edges, sample_normals
    (S, 3) float64 their normals; c0 (3,) the samples' centroid."""

    cams: dict
    V: np.ndarray
    normals: np.ndarray
    occluder: tuple
    outline: object
    R0: np.ndarray
    samples: np.ndarray
    sample_normals: np.ndarray
    c0: np.ndarray

    def place(self, p, s, Rm, T):
        """Points p (k, 3) of the generic head in the board frame (k, 3) at pose (s, Rm, T)."""
        return s * (p - self.c0) @ (Rm @ self.R0).T + T

    def pose(self, s, Rm, T) -> np.ndarray:
        """(4, 4) similarity of the pose (s, Rm, T)."""
        M = np.eye(4)
        M[:3, :3] = s * (Rm @ self.R0)
        M[:3, 3] = T - M[:3, :3] @ self.c0
        return M

    def seen(self, cam, X, Nx, s, Rm, T) -> np.ndarray:
        """(S,) bool: grid samples X (S, 3) with normals Nx (S, 3), placed at (s, Rm, T), that
        cam sees past the rest of the head (hair hides the scalp's grid)."""
        return visible(cam, self.place(self.occluder[0], s, Rm, T), self.occluder[1], X, Nx)

    def silhouette_pairs(self, s, Rm, T, max_px):
        """photo_pose._silhouette_pairs of the Face placed at (s, Rm, T), or None."""
        return silhouette_pairs(self.cams, self.outline, self.V, self.normals, self.occluder,
                                 lambda q: self.place(q, s, Rm, T), Rm @ self.R0, max_px)


def head_placement(cams, V, normals, edges, occluder, outline) -> _HeadPlacement:
    """The generic Face V (n, 3), normals (n, 3) with samples every ~4 mm along its painted
    edges (G, 2) int64 (a chamfer fit needs no denser), about the cameras' head axes."""
    R0 = head_rotation(cams)
    S, E, t = chain_samples(V, edges, 4.0)
    Ns = normals[E[:, 0]] * (1 - t[:, None]) + normals[E[:, 1]] * t[:, None]
    c0 = S.mean(axis=0)
    return _HeadPlacement(cams, V, normals, occluder, outline, R0, S, Ns, c0)


def paint_moments(skeletons: dict) -> dict:
    """{view: (centre (2,), radius)} (projection.moments) of the painted centre lines (H, W) bool."""
    img = {v: np.stack(np.nonzero(sk)[::-1], axis=1).astype(np.float64) for v, sk in skeletons.items()}
    return {v: moments(p) for v, p in img.items()}


def _rays_meet(cams: dict, mom: dict) -> np.ndarray:
    """(3,) the board-frame point nearest (least squares) to every camera's ray through its
    view's paint centroid (mom as paint_moments)."""
    rays = []
    for v, cam in cams.items():
        d = np.linalg.solve(cam.K, np.append(mom[v][0], 1.0))
        rays.append((cam.center, cam.R.T @ d / np.linalg.norm(d)))
    A, b = np.zeros((3, 3)), np.zeros(3)
    for o, d in rays:
        P = np.eye(3) - np.outer(d, d)
        A += P
        b += P @ o
    return np.linalg.solve(A, b)


def match_moments(head: _HeadPlacement, mom: dict, iterations: int):
    """The pose (s, Rm, T) whose visible grid samples have the paint's centroid and RMS
    radius (mom as paint_moments) in every view: rotation the cameras', the head centre
    first where the rays through the paint centroids meet."""
    T = _rays_meet(head.cams, mom)
    s = 1.0
    Rm = np.eye(3)
    for _ in range(iterations):
        X = head.place(head.samples, s, Rm, T)
        Nx = head.sample_normals @ (Rm @ head.R0).T
        J, r, ratios = [], [], []
        for v, cam in head.cams.items():
            vis = head.seen(cam, X, Nx, s, Rm, T)
            uv, depth = cam.project(X[vis])
            cm, rm = moments(uv)
            ci, ri = mom[v]
            z = float(np.median(depth))
            J.append(cam.K[:2, :2] @ cam.R[:2] / z)     # pixels per mm of head motion
            r.append(ci - cm)
            ratios.append(ri / rm)
        # one motion for both views: they share the vertical
        dT = np.linalg.lstsq(np.vstack(J), np.concatenate(r), rcond=None)[0]
        T = T + dT
        s *= float(np.sqrt(np.prod(ratios)))
    return s, Rm, T


def paint_distances(skeletons: dict) -> dict:
    """{view: (H, W) float32 px to the nearest painted centre line (H, W) bool}."""
    import cv2

    return {v: cv2.distanceTransform((~sk).astype(np.uint8), cv2.DIST_L2, 5) for v, sk in skeletons.items()}


def _chamfer_residual(p, head: _HeadPlacement, dts: dict, vis: dict, w_outline, s, Rm, T, sil):
    """(r,) px: the grid samples seen (vis {view: (S,) bool}) at the pose (s, Rm, T) moved by
    p (7,) (log scale, rotation vector, translation mm) sampled in the distance images dts,
    then, with silhouette pairs sil, the contour's outline offsets times w_outline."""
    from scipy.spatial.transform import Rotation

    Rr = Rotation.from_rotvec(p[1:4]).as_matrix() @ Rm
    Xp = head.place(head.samples, s * np.exp(p[0]), Rr, T + p[4:7])
    out = []
    for v, cam in head.cams.items():
        uv, _ = cam.project(Xp[vis[v]])
        out.append(sample_image(dts[v], uv))
    if sil is not None:
        # a few hundred outline points against thousands of grid samples: weighted up
        out.append(w_outline * outline_residual(
            head.cams, sil, lambda q: head.place(q, s * np.exp(p[0]), Rr, T + p[4:7])))
    return np.concatenate(out)


def chamfer(head: _HeadPlacement, dts: dict, s, Rm, T, w_outline):
    """Projected grid samples onto the painted centre lines (distance images dts {view:
    (H, W)}; and the contour onto the outline, weighted w_outline, unless 0): (s, Rm, T)
    refined, coarse to fine in the robust loss's scale."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    X = head.place(head.samples, s, Rm, T)
    Nx = head.sample_normals @ (Rm @ head.R0).T
    vis = {v: head.seen(cam, X, Nx, s, Rm, T) for v, cam in head.cams.items()}
    for f_scale in (6.0, 2.0):
        sil = head.silhouette_pairs(s, Rm, T, 15.0) if w_outline else None
        res = least_squares(_chamfer_residual, np.zeros(7), loss="soft_l1", f_scale=f_scale,
                            x_scale=np.array([0.02, 0.02, 0.02, 0.02, 5.0, 5.0, 5.0]), max_nfev=30,
                            args=(head, dts, vis, w_outline, s, Rm, T, sil))
        p = res.x
        s, Rm, T = s * np.exp(p[0]), Rotation.from_rotvec(p[1:4]).as_matrix() @ Rm, T + p[4:7]
    return s, Rm, T


def outline_offset_px(head: _HeadPlacement, s, Rm, T):
    """Median px of the Face's contour at (s, Rm, T) off the photos' outlines (looking up to
    60 px along the contour's normals), or None without an outline or its pairs."""
    sil = head.silhouette_pairs(s, Rm, T, 60.0) if head.outline is not None else None
    return float(np.median(np.abs(outline_residual(head.cams, sil, lambda q: head.place(q, s, Rm, T))))) \
        if sil else None


def outline_starts(head: _HeadPlacement, dts: dict, start, weights) -> list:
    """[function of no arguments -> (4, 4)]: one per outline weight, the chamfer fit (grid and
    outline together) from the outline's pose of start (s, Rm, T) (photo_pose._outline_fit,
    size, position and pitch about the head's left-right axis R0[:, 0]).  The outline's pose
    is computed once, when first asked for: a start that labels well never needs it."""
    from_outline = cache(lambda: outline_fit(head.cams, head.silhouette_pairs, head.place, *start, head.R0[:, 0]))
    return [lambda w=w: head.pose(*chamfer(head, dts, *from_outline(), w)) for w in weights]
