"""Junctions of a painted grid's centre lines, and the graph that links them.

- :func:`junctions`: skeleton pixels with >= 3 branches (crossing number), merged within a
  couple of pixels (thinning splits an X into two T's); each is then placed at the least-
  squares intersection of straight lines fitted to its branches a few pixels away, where
  thinning no longer bends them (sub-pixel, independent of the skeleton's quantisation);
  :func:`junction_zones` and :func:`placed` are its two halves.
- :func:`junction_graph`: two junctions are linked when a skeleton branch joins them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MERGE_PX", "FIT_PX", "ring_neighbours", "branch_count", "junctions", "junction_zones", "placed",
           "junction_graph"]

_NB = np.array([(-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1)])  # ring order


def ring_neighbours(skel: np.ndarray) -> np.ndarray:
    """(8, H, W) bool the 8 neighbours of every pixel, in ring order."""
    p = np.pad(skel, 1)
    H, W = skel.shape
    return np.stack([p[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] for dy, dx in _NB])


def branch_count(skel: np.ndarray) -> np.ndarray:
    """(H, W) int crossing number: 0 -> 1 transitions around each skeleton pixel."""
    ring = ring_neighbours(skel).astype(np.int8)
    trans = ((ring == 0) & (np.roll(ring, -1, axis=0) == 1)).sum(axis=0)
    # a neighbour pair (edge + corner) touching each other counts once; crossing number
    # alone undercounts dense 4-connected clusters, so also take the plain count
    count = ring.sum(axis=0)
    return np.where(skel, np.maximum(trans, np.where(count >= 4, 3, 0)), 0)


MERGE_PX, FIT_PX = 2.5, (3.0, 8.0)
"""detect_grid's merging reach (px) of junction pixels, and the (inner, outer) radii (px) of
the branch pixels its line fits use."""


def junctions(skel: np.ndarray, strength: np.ndarray, merge_px: float = MERGE_PX,
              fit_px: tuple[float, float] = FIT_PX):
    """Junctions of a skeleton.

    skel : (H, W) bool; strength : (H, W) float paint strength (0 off the paint); merge_px : junction pixels closer than this are one junction;
    fit_px : (inner, outer) radius of the branch pixels used for the line fits
    returns points (J, 2) float64 sub-pixel (x, y), label image (H, W) int32 of the junction
    zones (0 none, k+1 junction k), the skeleton branches without the zones (H, W) int32, and
    refined (J,) bool: two or more straight branches placed the junction (else it is a blob
    or a tight bend, kept for the graph but not trusted as a position)
    """
    pts, zl, branches = junction_zones(skel, merge_px)
    return placed(pts, zl, branches, strength, fit_px)


def junction_zones(skel: np.ndarray, merge_px: float):
    """Junction zones of :func:`junctions` before their placement: centroids (J, 2), zone
    labels and branch labels; J alone is what fitting.photo.grid_detect.detect_grid compares two paints by."""
    import cv2

    jp = branch_count(skel) >= 3
    k = int(np.ceil(merge_px))
    zone = cv2.dilate(jp.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1)))
    zone &= skel.astype(np.uint8)
    n, zl = cv2.connectedComponents(zone, connectivity=8)
    # a zone with few junction pixels stays; centroids as the starting point
    ys, xs = np.nonzero(zl)
    lab = zl[ys, xs] - 1
    cnt = np.bincount(lab, minlength=n - 1).astype(np.float64)
    cx = np.bincount(lab, xs, minlength=n - 1) / np.maximum(cnt, 1)
    cy = np.bincount(lab, ys, minlength=n - 1) / np.maximum(cnt, 1)
    rest = skel & (zl == 0)
    _, branches = cv2.connectedComponents(rest.astype(np.uint8), connectivity=8)
    return np.stack([cx, cy], axis=1), zl, branches


def placed(pts, zl, branches, strength, fit_px):
    for _ in range(2):          # re-centre the annulus on the estimate
        pts, ok = _refine(pts, strength, branches, fit_px)
    return pts, zl.astype(np.int32), branches.astype(np.int32), ok


def _refine(p0: np.ndarray, strength: np.ndarray, branches: np.ndarray, fit_px) -> np.ndarray:
    """(J, 2) least-squares intersection of the branch lines around each start point (J, 2).

    The lines are fitted to the paint itself (pixels weighted by ``strength`` (H, W), in an
    annulus fit_px around the start), not to the skeleton, whose thinning shifts even-width
    lines by half a pixel; each paint pixel belongs to the nearest skeleton branch
    (``branches`` (H, W) int32 labels), so arms that touch near the crossing stay apart."""
    from scipy.spatial import cKDTree

    r0, r1 = fit_px
    R = int(np.ceil(r1)) + 1
    yy, xx = np.mgrid[-R:R + 1, -R:R + 1]
    out = p0.copy()
    ok = np.zeros(len(p0), bool)
    H, W = strength.shape
    for j, (x, y) in enumerate(p0):
        ix, iy = int(round(x)), int(round(y))
        if ix - R < 0 or iy - R < 0 or ix + R >= W or iy + R >= H:
            continue
        win = (slice(iy - R, iy + R + 1), slice(ix - R, ix + R + 1))
        w, bl = strength[win], branches[win]
        gx, gy = xx + ix, yy + iy
        d = np.hypot(gx - x, gy - y)
        ring = (w > 0) & (d >= r0) & (d <= r1)
        sk = (bl > 0) & (d >= r0 - 1) & (d <= r1 + 1)
        if ring.sum() < 8 or sk.sum() < 4:
            continue
        sp = np.stack([gx[sk], gy[sk]], axis=1).astype(np.float64)
        q = np.stack([gx[ring], gy[ring]], axis=1).astype(np.float64)
        dd, nn = cKDTree(sp).query(q)
        lab = np.where(dd <= 3.0, bl[sk][nn], 0)
        wq = w[ring]
        A = np.zeros((2, 2))
        b = np.zeros(2)
        used = 0
        for k in np.unique(lab[lab > 0]):
            sel = lab == k
            if sel.sum() < 4:
                continue
            qk, wk = q[sel], wq[sel]
            c = (qk * wk[:, None]).sum(axis=0) / wk.sum()
            C = ((qk - c) * wk[:, None]).T @ (qk - c) / wk.sum()
            ev, evec = np.linalg.eigh(C)
            if ev[1] < 4.0 * ev[0]:          # not a line piece (a blob, a tight bend)
                continue
            nrm = evec[:, 0]
            A += np.outer(nrm, nrm)
            b += nrm * (nrm @ c)
            used += 1
        if used >= 2 and np.linalg.cond(A + 1e-3 * np.eye(2)) < 1e3:
            lam = 0.05
            xr = np.linalg.solve(A + lam * np.eye(2), b + lam * p0[j])
            if np.linalg.norm(xr - p0[j]) < r0 + 1.5:
                out[j] = xr
                ok[j] = True
    return out, ok


def junction_graph(zones: np.ndarray, branches: np.ndarray, n: int):
    """Junction pairs joined by a skeleton branch: edges (E, 2) int64 (i < j), length (E,) px.

    zones (H, W) int32 junction zone labels (k+1), branches (H, W) int32 branch labels"""
    import cv2

    # which zones each branch touches: look at branch pixels next to zone pixels
    zd = cv2.dilate(zones.astype(np.float32), np.ones((3, 3), np.uint8)).astype(np.int64)
    # dilate by max label is biased when two zones touch one branch end; take both labels
    ze = -cv2.dilate(-zones.astype(np.float32) - (zones == 0) * 1e9, np.ones((3, 3), np.uint8)).astype(np.int64)
    bl = branches.astype(np.int64)
    m = bl > 0
    pairs = np.concatenate([np.stack([bl[m], zd[m]], 1), np.stack([bl[m], ze[m]], 1)])
    pairs = pairs[(pairs[:, 1] > 0) & (pairs[:, 1] <= n)]
    pairs = np.unique(pairs, axis=0)
    length = np.bincount(bl[m], minlength=int(bl.max()) + 1).astype(np.float64)
    order = np.argsort(pairs[:, 0], kind="stable")
    pairs = pairs[order]
    starts = np.flatnonzero(np.r_[True, pairs[1:, 0] != pairs[:-1, 0]])
    counts = np.diff(np.r_[starts, len(pairs)])
    two = starts[counts == 2]
    e = np.stack([pairs[two, 1], pairs[two + 1, 1]], axis=1) - 1
    L = length[pairs[two, 0]]
    e = np.sort(e, axis=1)
    keep = e[:, 0] != e[:, 1]
    e, L = e[keep], L[keep]
    e, idx = np.unique(e, axis=0, return_index=True)
    return e.astype(np.int64), L[idx]
