"""Dark marks on the skin (painted dots, moles, freckles) found on coloured scans and followed
from the neutral scan to a capture.

A mark seen on both scans is a correspondence the surface's shape cannot give: skin that
slides along itself (a lip corner drawn back, the chin's skin stretching as the jaw opens)
looks the same to geometry.  Motion capture paints dots for that reason; a person's moles do
the same where they are.  The texture-flow step (:mod:`adt_synthesis.texture_flow`) reads
dense optical flow, which loses track over a few millimetres; a mark is found wherever it
went, as long as the next mark is farther than that.

1. :func:`find_marks`: points darker than the median of their ``cell_mm`` grid cell by
   ``contrast``, grouped (connected within twice the scan's point spacing), a group kept
   when it is mark-sized and away from the scan's border; its centre weighted by darkness.
2. :func:`attach_marks`: the neutral scan's marks fixed to the fitted neutral (triangle,
   barycentric).
3. :func:`mark_slide`, per round: the attached marks carried by the current registration,
   matched one to one to the capture's (mutual nearest within ``match_mm``, the nearest
   clearly nearer than the second); the marks that moved more than the findings' noise
   (SIGNIFICANT, judged on the still skin's marks) with their neighbours moving their way
   give their tangential offsets to a smooth (bilaplacian) field, held at zero on the still
   regions and beyond the marks' spacing; the caller's normal correction puts the skin back
   on the scan.  A round is kept when the moved marks' median offset drops by ``min_gain``.

Measured in docs/capture_registration.md, "Painted dots".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import factorized
from scipy.spatial import cKDTree

from adt_synthesis.texture_flow import luminance
from fitting.scan.cleaning import cell_ids, median_spacing
from headmodel.geometry import mesh_edges, vertex_normals
from headmodel.surface_distance import SurfacePoints, attach_points

__all__ = ["MarkOptions", "find_marks", "attach_marks", "mark_slide", "SIGNIFICANT"]

# a mark moves the skin when its offset exceeds this many times the median offset of the
# still skin's marks (the two findings' noise), and the marks round it moved its way by more
# than that noise.  For a 3D normal spread 2.5 % would lie beyond twice the median; the
# findings' noise has a longer tail (hinge seed 0, where the registration is right to 0.05 mm
# at the marks: 17 of 95 beyond twice, 3 beyond three times)
SIGNIFICANT = 3.0


@dataclass(frozen=True)
class MarkOptions:
    """Settings of :func:`find_marks` and :func:`mark_slide`.

    contrast       : a mark's points are darker than their cell's median grey by this share
    cell_mm        : edge of the grid cells whose median grey is the skin's (a mark must
                     cover well under half a cell: a 4 mm dot covers 50 % of a 5 mm cell's
                     area at most, and that only centred)
    min_points     : points a mark needs (fewer is noise, or a mark seen edge-on)
    max_diameter_mm: larger dark groups are not marks (brows, nostrils, the lip line)
    match_mm       : a carried mark and a capture mark farther apart are not matched
    ratio          : the nearest capture mark must be nearer than ``ratio`` times the second
    min_marks      : matched marks a round needs
    min_moving     : marks that moved a round needs (one alone is not told from a finding's
                     error: on unmoved dotted skin one in eight scans had one)
    smooth         : weight of the field's bilaplacian smoothness against the marks' offsets
    rounds         : most rounds (each re-matches from the moved skin)
    min_gain       : a round is kept when it lowers the matched marks' median offset by this share
    attach_mm      : neutral marks farther from the fitted neutral are not attached
    border_mm      : a mark whose edge comes this near the scan's border is left out (the
                     working cloud's border is flagged a voxel or two inside the rim)
    """

    contrast: float = 0.2
    cell_mm: float = 5.0
    min_points: int = 4
    max_diameter_mm: float = 6.0
    match_mm: float = 6.0
    ratio: float = 0.8
    min_marks: int = 8
    min_moving: int = 3
    smooth: float = 0.1
    rounds: int = 3
    min_gain: float = 0.05
    attach_mm: float = 1.0
    border_mm: float = 3.0


def find_marks(points: np.ndarray, colors: np.ndarray, border: np.ndarray | None = None, *,
               options: MarkOptions = MarkOptions()) -> np.ndarray:
    """(K, 3) centres of the dark marks on a coloured scan: points (S, 3) mm, colors (S, 3) RGB
    in [0, 1]; border (B, 3) the scan's border points (a working cloud's, in the same frame)
    or None.  A mark near the border (a hole's rim, the eye openings, the outer rim) is left
    out: part of it may be missing, and its centre with it.  (0, 3) when there are none, or
    no colours."""
    P = np.asarray(points, np.float64)
    if colors is None or len(P) < options.min_points:
        return np.zeros((0, 3))
    if len(colors) != len(P):
        raise ValueError(f"find_marks: {len(colors)} colours for {len(P)} points")
    grey = luminance(colors)
    ref = _cell_medians(P, grey, options.cell_mm)
    darkness = 1.0 - grey / np.maximum(ref, 1e-6)
    dark = np.flatnonzero(darkness > options.contrast)
    if len(dark) < options.min_points:
        return np.zeros((0, 3))
    spacing = median_spacing(P)
    pairs = cKDTree(P[dark]).query_pairs(2.0 * spacing, output_type="ndarray")
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(dark),) * 2)
    n, label = connected_components(graph, directed=False)
    size = np.bincount(label, minlength=n)
    w = darkness[dark]
    wsum = np.bincount(label, w, minlength=n)
    centre = np.column_stack([np.bincount(label, w * P[dark, k], minlength=n) for k in range(3)]) / wsum[:, None]
    reach = np.zeros(n)
    np.maximum.at(reach, label, np.linalg.norm(P[dark] - centre[label], axis=1))
    keep = (size >= options.min_points) & (2.0 * reach <= options.max_diameter_mm)
    if border is not None and len(border) and keep.any():
        d, _ = cKDTree(np.asarray(border, np.float64)).query(centre)
        keep &= d > reach + options.border_mm
    centre = _refined(P, darkness, centre[keep], reach[keep] + 2.0 * spacing, options.contrast / 2.0)
    return _merged(centre, options.max_diameter_mm / 2.0)


def _merged(centre, within):
    """(K', 3): centres nearer each other than ``within`` mm averaged into one (the pieces of
    one mark split at the threshold, which the re-weighting brings together)."""
    pairs = cKDTree(centre).query_pairs(within, output_type="ndarray")
    n, label = connected_components(sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                                                  shape=(len(centre),) * 2), directed=False)
    count = np.bincount(label, minlength=n)
    return np.column_stack([np.bincount(label, centre[:, k], minlength=n) for k in range(3)]) / count[:, None]


def _refined(P, darkness, centre, radius, floor, rounds: int = 3):
    """(K, 3) mark centres re-weighted over every point within ``radius`` (K,) of them, by
    darkness above ``floor``: the points just past the threshold no longer decide where a
    mark's edge is (on the synthetic dotted skin the centres come 0.38 -> 0.24 mm median
    from the painted ones)."""
    tree = cKDTree(P)
    w_all = np.clip(darkness - floor, 0.0, None)
    for _ in range(rounds):
        for k, near in enumerate(tree.query_ball_point(centre, radius)):
            w = w_all[near]
            if w.sum() > 0:
                centre[k] = w @ P[near] / w.sum()
    return centre


def _cell_medians(P, grey, cell_mm):
    """(S,) the median grey of each point's grid cell."""
    cid = cell_ids(P, cell_mm)
    order = np.lexsort((grey, cid))
    counts = np.bincount(cid)
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    return grey[order][starts + counts // 2][cid]


def attach_marks(V0: np.ndarray, F: np.ndarray, marks: np.ndarray, *, max_mm: float = 1.0) -> SurfacePoints:
    """The neutral scan's marks (K, 3) in the model's frame attached to the fitted neutral
    V0 (n, 3), F (m, 3) at their closest points (those within ``max_mm`` of it)."""
    return attach_points(marks, V0, F, max_mm)[0]


def _matches(A, B, match_mm, ratio):
    """(i, j) index arrays: A[i] and B[j] mutual nearest within match_mm, each A's nearest B
    nearer than ``ratio`` times its second (so two marks near one are left out)."""
    if len(A) == 0 or len(B) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    d, j = cKDTree(B).query(A, k=2)
    _, back = cKDTree(A).query(B)
    i = np.arange(len(A))
    ok = (d[:, 0] <= match_mm) & (d[:, 0] < ratio * d[:, 1]) & (back[j[:, 0]] == i)
    return i[ok], j[ok, 0]


def _support(X, off):
    """(K,) how far the marks round each mark X (K, 3) moved its way: the mean offset of the
    others within 1.5 spacings, along its own offset off (K, 3).  Skin moves smoothly, so a
    mark whose neighbours stay is taken for a finding's error (a single such mark was the
    long tail of the findings' noise on every scan measured)."""
    near = cKDTree(X).query_ball_point(X, 1.5 * _spacing(X))
    unit = off / np.maximum(np.linalg.norm(off, axis=1, keepdims=True), 1e-12)
    out = np.zeros(len(X))
    for k, nb in enumerate(near):
        nb = [m for m in nb if m != k]
        if nb:
            out[k] = float(off[nb].mean(axis=0) @ unit[k])
    return out


def _spacing(X):
    """The median distance (mm) from each of the points X (K, 3) to the next."""
    return float(np.median(cKDTree(X).query(X, k=2)[0][:, 1]))


def _field(F, n, tri, bary, offsets, still, smooth):
    """(n, 3) smooth displacements through the marks' offsets (K, 3) at (tri, bary): the
    minimiser of sum_k |sum_c b_kc d_c - o_k|^2 + smooth |L d|^2 (L the mesh's
    degree-normalised graph Laplacian: no cones at the marks, as a membrane would make),
    still (n,) vertices pinned at zero."""
    E = mesh_edges(F)
    A = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n)).tocsr()
    A = A + A.T
    deg = np.maximum(np.asarray(A.sum(axis=1)).ravel(), 1.0)
    L = sp.eye(n) - sp.diags(1.0 / deg) @ A
    k = len(tri)
    B = sp.coo_matrix((bary.ravel(), (np.repeat(np.arange(k), 3), F[tri].ravel())), shape=(k, n)).tocsr()
    pin = sp.diags(np.where(still, 1e4, 0.0))
    solve = factorized(sp.csc_matrix(B.T @ B + smooth * (L.T @ L) + pin + 1e-8 * sp.eye(n)))
    rhs = B.T @ offsets
    return np.column_stack([solve(rhs[:, c]) for c in range(3)])


def mark_slide(Y: np.ndarray, F: np.ndarray, attached: SurfacePoints, marks: np.ndarray, still: np.ndarray,
               refine, options: MarkOptions = MarkOptions()) -> tuple[np.ndarray, dict]:
    """The registered skin Y (n, 3) slid along the surface so the neutral's marks
    ``attached`` land on the capture's ``marks`` (K, 3, the model's frame); F (m, 3);
    still (n,) bool held; refine: Y -> Y put back on the scan.  Returns (Y, info: marks on
    each side; per round the marks matched, the findings' noise (mm), the marks that moved and
    their median offset before and after; the rounds kept)."""
    info = {"neutral_marks": int(len(attached.tri)), "capture_marks": int(len(marks)), "matched": [],
            "noise_mm": [], "significant": [], "median_offset_mm": [], "rounds_kept": 0}
    for _ in range(options.rounds):
        pred = attached.carried(Y, F)
        i, j = _matches(pred, marks, options.match_mm, options.ratio)
        info["matched"].append(int(len(i)))
        if len(i) < options.min_marks:
            break
        off = marks[j] - pred[i]
        size = np.linalg.norm(off, axis=1)
        # a mark's offset is its finding's noise (both scans') until it is clearly larger:
        # the still skin's marks, which the rigid pose has placed, show how large that is
        on_still = np.all(still[F[attached.tri[i]]], axis=1)
        noise = float(np.median(size[on_still] if on_still.sum() >= options.min_marks else size))
        moves = (size > SIGNIFICANT * noise) & (_support(pred[i], off) > noise)
        info["noise_mm"].append(noise)
        info["significant"].append(int(moves.sum()))
        if moves.sum() < options.min_moving:
            break
        nrm = attached.carried(vertex_normals(Y, F), F)[i]
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        tangential = np.where(moves[:, None], off - np.sum(off * nrm, axis=1, keepdims=True) * nrm, 0.0)
        # the field reaches as far as the marks are spaced: beyond, nothing says how the skin
        # moved, and a smooth field left free there runs on (with the true offsets at every
        # mark, an ICT-FaceKit jaw opening's face came 1.64 -> 1.74 mm off free, 1.19 so held)
        far = cKDTree(pred[i]).query(Y)[0] > _spacing(pred[i])
        moved = refine(Y + _field(F, len(Y), attached.tri[i], attached.bary[i], tangential, still | far,
                                  options.smooth))
        before = float(np.median(size[moves]))
        after = float(np.median(np.linalg.norm(marks[j] - attached.carried(moved, F)[i], axis=1)[moves]))
        info["median_offset_mm"].append([before, after])
        if after > (1.0 - options.min_gain) * before:
            break
        Y = moved
        info["rounds_kept"] += 1
    return Y, info
