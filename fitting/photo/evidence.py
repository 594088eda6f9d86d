"""What the photos and the generic head say of a finished photo fit, without the truth.

A patch of the grid labelled a row off agrees with itself, and the fit meets its labels
to a fraction of a pixel, so the labels' own residual cannot show it (seeds 13 and 14: the
labelled junctions' p90 residual 0.4-0.8 px, like the right fits').  What the shifted
patch leaves behind is where it meets the correctly labelled rest:

- **lines off the paint**: projected into a photo, the fitted grid's lines that lie next
  to labelled nodes should run along painted lines; where a patch was shifted a row, the
  rows between it and the rest are squeezed or stretched and their projected lines cross
  skin (seed 13: its forehead a row up, the rows above the eyes off the eyebrows' paint);
- **squeezed lines**: grid lines of the fitted face much shorter than the generic head's
  (a row's worth of motion taken up in one chain; seed 14: its upper lip a row off).

Both are measured on the generic head's grid chains (``fitting.photo.pose.GridModel``).
A start whose evidence fails makes the fit try its other starts (fitting.photo.starts;
seed 14's next start labels the lip right); if none passes, fitting.photo.checks refuses.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

from fitting.photo.projection import visible
from headmodel.geometry import vertex_normals

__all__ = ["OFF_PAINT_PX", "SEEN_MIN_COS", "SQUEEZE_RATIO", "FACE_MARGIN_PX", "off_paint_shares", "squeezed_chains",
           "squeezed", "face_cover"]

OFF_PAINT_PX = 3.0
"""A fitted grid line is off the paint when the median distance (px) of its projection to
the photo's painted centre lines exceeds this: more than a line's width (2-4 px), well
under a row's spacing (seed 13's wrong labels sit 18-25 px from their nodes)."""

SEEN_MIN_COS = 0.3
"""A chain is judged in a photo when both its end nodes face that camera at least this much
(cosine): at grazing angles neighbouring lines merge and a line's paint is not resolved."""

SQUEEZE_RATIO = 0.6
"""A fitted grid chain is squeezed when it is shorter than this share of the generic head's
(both scaled by their median chain ratio): right fits' shortest chains are 0.40-0.82 of it,
one or two per fit below 0.6."""


FACE_MARGIN_PX = 5.0
"""How far (px) round the projected labelable face a junction still counts as the face's in
:func:`face_cover`: a junction sits up to a line's width or two off its node's projection."""


def _chain_lengths(V: np.ndarray, gm) -> np.ndarray:
    return np.array([np.linalg.norm(np.diff(V[c], axis=0), axis=1).sum() for c in gm.chains])


def squeezed_chains(rest: np.ndarray, V: np.ndarray, gm, allowed: np.ndarray) -> np.ndarray:
    """(C,) bool grid chains (gm.chains) between allowed (N,) bool nodes whose length on the
    fit V (n, 3) is under SQUEEZE_RATIO of their length on the placed generic rest (n, 3),
    after dividing out the median ratio (the head's size)."""
    a, b = gm.adj[:, 0], gm.adj[:, 1]
    judged = allowed[a] & allowed[b]
    r = _chain_lengths(V, gm) / np.maximum(_chain_lengths(rest, gm), 1e-9)
    r = r / np.median(r[judged])
    return judged & (r < SQUEEZE_RATIO)


def squeezed(rest: np.ndarray, V: np.ndarray, gm, allowed: np.ndarray, labels: dict) -> dict:
    """{'share': squeezed chains (squeezed_chains) of all chains, 'chains': how many, 'view':
    the view (labels {view: (J,) int64}) labelling most of their end nodes: where the
    wrong patch is}."""
    sq = squeezed_chains(rest, V, gm, allowed)
    ends = set(gm.adj[sq].ravel().tolist())
    touch = {v: len(ends & set(lab[lab >= 0].tolist())) for v, lab in labels.items()}
    return {"share": float(sq.mean()), "chains": int(sq.sum()), "view": max(touch, key=touch.get)}


def _near_labels(labels: np.ndarray, gm) -> np.ndarray:
    """(N,) bool grid nodes labelled in a view (labels (J,) int64) or a grid neighbour of one."""
    lab = np.zeros(len(gm.nodes), bool)
    lab[labels[labels >= 0]] = True
    a, b = gm.adj[:, 0], gm.adj[:, 1]
    near = lab.copy()
    near[a[lab[b]]] = True
    near[b[lab[a]]] = True
    return near


def _median_distance(dist: np.ndarray, cam, V: np.ndarray, chain: np.ndarray) -> float:
    """Median over points along the projected chain (k,) of the distance image dist (H, W)."""
    uv, _ = cam.project(V[chain])
    t = np.linspace(0.0, 1.0, 8)[1:-1, None]
    s = (uv[:-1, None, :] + t[None] * (uv[1:] - uv[:-1])[:, None, :]).reshape(-1, 2)
    h, w = dist.shape
    x = np.clip(np.round(s[:, 0]).astype(np.int64), 0, w - 1)
    y = np.clip(np.round(s[:, 1]).astype(np.int64), 0, h - 1)
    return float(np.median(dist[y, x]))


def off_paint_shares(cams: dict, skeletons: dict, labels: dict, V: np.ndarray, F: np.ndarray, occluder,
                     gm, allowed: np.ndarray, *, off_px: float = OFF_PAINT_PX) -> dict:
    """{view: {'share': share of judged chains off the paint, 'chains': how many judged}}.

    cams {view: Camera}; skeletons {view: (H, W) bool painted centre lines}; labels {view:
    (J,) int64}; V (n, 3), F (f, 3) the fitted Face; occluder (V (m, 3), F (f, 3)) the whole
    fitted head; allowed (N,) bool nodes that may be labelled.  Judged: chains whose end
    nodes are allowed, seen (SEEN_MIN_COS, not hidden) and labelled in that view or next
    to a label: away from labels the fit follows the generic head, not the paint.  off_px:
    the median distance (px) past which a line is off the paint (OFF_PAINT_PX; more on
    photos resampled finer, fitting.photo.upscale)."""
    a, b = gm.adj[:, 0], gm.adj[:, 1]
    N = vertex_normals(V, F)[gm.nodes]
    out = {}
    for v, cam in cams.items():
        seen = visible(cam, occluder[0], occluder[1], V[gm.nodes], N, min_cos=SEEN_MIN_COS) & allowed
        seen &= _near_labels(labels[v], gm)
        judged = np.flatnonzero(seen[a] & seen[b])
        dist = distance_transform_edt(~np.asarray(skeletons[v], bool))
        off = [_median_distance(dist, cam, V, gm.chains[i]) > off_px for i in judged.tolist()]
        out[v] = {"share": float(np.mean(off)) if off else 0.0, "chains": int(len(judged))}
    return out


def face_cover(cams: dict, junctions: dict, labels: dict, V: np.ndarray, F: np.ndarray, occluder,
               allowed_vertices: np.ndarray, *, margin_px: float = FACE_MARGIN_PX) -> dict:
    """{view: {'share': share of the junctions on the labelable face that are labelled,
    'junctions': how many lie there}}: a cover whose denominator leaves out the paint the grid
    does not reach (hair, ear folds, a collar, a shirt's pattern), which the share of all
    junctions (fitting.photo.checks.labelling_shares) counts against the fit.

    cams {view: Camera}; junctions {view: (J, 2) px}; labels {view: (J,) int64}; V (n, 3),
    F (f, 3) the fitted Face; occluder (V (m, 3), F (f, 3)) the whole fitted head;
    allowed_vertices (n,) bool the Face vertices whose grid may be labelled.  The labelable
    face: the triangles of allowed vertices that face the camera (SEEN_MIN_COS: where its
    paint is resolved, as for off_paint_shares) and are not hidden, projected, grown by
    margin_px.  A label at a more grazing angle (the fit labels down to
    fitting.photo.rounds.LABEL_MIN_COS) may lie outside it and count in neither part."""
    import cv2

    N = vertex_normals(V, F)
    out = {}
    for v, cam in cams.items():
        seen = visible(cam, occluder[0], occluder[1], V, N, min_cos=SEEN_MIN_COS) & allowed_vertices
        tri = F[seen[F].all(axis=1)]
        uv, _ = cam.project(V)
        mask = np.zeros((cam.height, cam.width), np.uint8)
        if len(tri):
            cv2.fillPoly(mask, list(np.round(uv[tri]).astype(np.int32)), 1)
        r = int(round(margin_px))
        mask = cv2.dilate(mask, np.ones((2 * r + 1, 2 * r + 1), np.uint8)) if r > 0 else mask
        J = np.asarray(junctions[v], np.float64).reshape(-1, 2)
        x = np.clip(np.round(J[:, 0]).astype(np.int64), 0, cam.width - 1)
        y = np.clip(np.round(J[:, 1]).astype(np.int64), 0, cam.height - 1)
        inside = mask[y, x] > 0
        n = int(inside.sum())
        out[v] = {"share": float((np.asarray(labels[v])[inside] >= 0).sum() / n) if n else 0.0, "junctions": n}
    return out
