"""The head's outline in each photo and the fit term that pulls the model's occluding contour
onto it (issue 7: "profile and outline of the side and front views as extra constraints").

The grid leaves the silhouette poorly held: nodes there are seen at a grazing angle, crowd,
and are often labelled in one view only, so the profile of nose, lips and chin in the side
photo and the jaw in the front photo follow only the smooth deformation.  The photos have a
plain background, so the outline is cheap and exact:

1. :func:`head_mask`: pixels far in colour from the wall (:func:`background`, a quadratic
   fitted to the image's border: the wall is lit unevenly), the board's quad cut out, holes
   filled, the component that holds the paint; :func:`photo_outline` adds where the outline
   may be trusted (not at the board's cut or the image border).
2. :func:`contour_vertices`: Face vertices on the current model's occluding contour seen by
   a camera: nearly perpendicular to the view ray, and rays cast outwards from the vertex
   (along the projected normal) miss the whole head within a couple of pixels, so the vertex
   is on the outer silhouette, not behind an ear or under the hair; where the model's own
   silhouette lies along that line is kept.
3. :func:`outline_offsets`: along the same line, the signed distance (px) to where the
   smoothed head mask crosses 0.5 (inside to outside), the crossing nearest the vertex.
4. :func:`outline_constraints`: each such vertex is held to the viewing ray through the
   point its silhouette must move to (free along the ray: a silhouette gives no depth), the
   ray constraint the single-view grid nodes use, so :func:`fitting.photo.triangulate.deform`
   takes them; :func:`outline_terms` packs them for fit_photos, :func:`outline_distance`
   measures what is left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fitting.photo.cameras import board_spec
from fitting.photo.triangulate import deform, ray_constraints
from headmodel.geometry import vertex_normals
from headmodel.surface_distance import point_to_surface

__all__ = ["Outline", "photo_outline", "photo_outlines", "board_quad_px", "board_area", "thin_lines", "lined_area",
           "head_mask", "background", "smooth_mask", "contour_vertices", "outline_offsets", "outline_matches",
           "outline_constraints", "outline_terms", "outline_only_deform", "outline_distance", "away_from_parts"]


@dataclass
class Outline:
    """A photo's head outline: mask (H, W) bool the head; smooth (H, W) float32 the mask
    blurred (its 0.5 level is the outline); trusted (H, W) bool where an outline point may
    be used (not where the board was cut out, not at the image border)."""

    mask: np.ndarray
    smooth: np.ndarray
    trusted: np.ndarray


def photo_outline(image: np.ndarray, board_quad: np.ndarray | None = None, paint: np.ndarray | None = None,
                  margin_px: int = 12) -> Outline:
    """The Outline of the head in a photo (H, W, 3) uint8; board_quad (4, 2) px, paint
    (H, W) bool as for :func:`head_mask`; margin_px: the outline that close to the board's
    cut or the image border is the cut's, not the head's."""
    import cv2

    m = head_mask(image, board_quad, paint)
    bad = np.zeros(m.shape, np.uint8)
    if board_quad is not None:
        cv2.fillConvexPoly(bad, np.round(board_quad).astype(np.int32), 1)
        bad = cv2.dilate(bad, np.ones((9 + 2 * margin_px,) * 2, np.uint8))
    bad[:margin_px], bad[-margin_px:], bad[:, :margin_px], bad[:, -margin_px:] = 1, 1, 1, 1
    return Outline(m, smooth_mask(m), bad == 0)


def board_quad_px(camera, obj: np.ndarray, square_mm: float, pad_squares: float = 1.7) -> np.ndarray:
    """(4, 2) px corners of the board's printed area plus its white margin: the detected
    corners' board-frame box obj (n, 3) grown by pad_squares squares (the outer row of
    squares, the quiet zone and some slack), projected by the board-frame camera."""
    lo, hi = obj[:, :2].min(axis=0) - pad_squares * square_mm, obj[:, :2].max(axis=0) + pad_squares * square_mm
    quad = np.array([[lo[0], lo[1], 0.0], [hi[0], lo[1], 0.0], [hi[0], hi[1], 0.0], [lo[0], hi[1], 0.0]])
    return camera.project(quad)[0]


def board_area(shape, board_quad: np.ndarray | None, margin_px: int = 4) -> np.ndarray:
    """(H, W) bool the board: its quad (4, 2) px (:func:`board_quad_px`) grown by margin_px
    (none without a quad).  No paint is there: its markers' edges are lines and crossings too."""
    import cv2

    cut = np.zeros(shape[:2], np.uint8)
    if board_quad is not None:
        cv2.fillConvexPoly(cut, np.round(board_quad).astype(np.int32), 1)
        cut = cv2.dilate(cut, np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8))
    return cut > 0


def head_mask(image: np.ndarray, board_quad: np.ndarray | None = None, paint: np.ndarray | None = None,
              threshold: float = 12.0, border_px: int = 12) -> np.ndarray:
    """(H, W) bool the head in a photo (H, W, 3) uint8 on a plain background.

    threshold : least RGB distance (8-bit levels) from the background (:func:`background`),
    raised to 3 times the border's 90th percentile on noisy photos; board_quad (4, 2) px is
    cut out (the board is the other thing on the background); paint (H, W) bool picks the
    component (the head carries the grid), else the one with the most :func:`thin_lines`."""
    import cv2

    im = cv2.GaussianBlur(np.asarray(image, np.float32)[..., :3], (0, 0), 1.0)
    bg = background(im, border_px)
    dist = np.linalg.norm(im - bg, axis=2)
    # sensor noise raises the wall's own scatter: stay well above it
    ring = np.concatenate([dist[:border_px].ravel(), dist[-border_px:].ravel(), dist[:, :border_px].ravel(),
                           dist[:, -border_px:].ravel()])
    # what sticks out of the wall at the border (a shirt, a shoulder) is no noise: the
    # same rule as background()'s refit
    ring = ring[ring < max(6.0, 3.0 * float(np.median(ring)))]
    threshold = max(threshold, 3.0 * float(np.percentile(ring, 90)))
    fg = _half_contrast((dist > threshold).astype(np.uint8), dist)
    cut = board_area(fg.shape, board_quad)
    fg[cut] = 0
    # noise specks out, thin gaps (dark hair against a dark wall) closed
    fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (7, 7)))
    n, lab = cv2.connectedComponents(fg, connectivity=8)
    if n <= 1:
        return np.zeros(fg.shape, bool)
    if paint is None or not np.any(paint & (lab > 0)):
        # before the paint is known: the part with the most thin lines of any colour.  The
        # largest part can be a shirt the board cuts off from the head, or the head's soft
        # shadow on the wall
        paint = thin_lines(image)
    # the part most of them fall on; the largest when none does
    votes = lab[paint & (lab > 0)] if np.any(paint & (lab > 0)) else lab[lab > 0]
    keep = np.bincount(votes, minlength=n)[1:].argmax() + 1
    m = (lab == keep).astype(np.uint8)
    # holes (eyes, background-coloured hair inside the head) filled: flood the outside
    h, w = m.shape
    flood = np.pad(m, 1).copy()
    cv2.floodFill(flood, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 2)
    # a board held in front of the chest is a hole in the head and shirt: it stays out
    return (flood[1:-1, 1:-1] != 2) & ~cut


def thin_lines(image: np.ndarray, width_px: int = 9, contrast: float = 12.0) -> np.ndarray:
    """(H, W) bool pixels on thin lines lighter or darker than what lies about them (white and
    black top-hats of the lightly blurred luminance over a disc of ``width_px``, over
    ``contrast`` levels) in a photo (H, W, 3): a painted grid is thousands of them, a wall, a
    shadow or a plain shirt few."""
    import cv2

    g = cv2.GaussianBlur(np.asarray(image, np.float32)[..., :3], (0, 0), 1.0).mean(axis=2)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (width_px, width_px))
    top = np.maximum(cv2.morphologyEx(g, cv2.MORPH_TOPHAT, k), cv2.morphologyEx(g, cv2.MORPH_BLACKHAT, k))
    return top > contrast


def lined_area(lines: np.ndarray, window_px: int = 41, min_share: float = 0.02) -> np.ndarray:
    """(H, W) bool where a painted junction can be, from a photo's :func:`thin_lines` (H, W)
    bool: at least min_share of the window_px box about it is on them.  A junction's own
    crossing lines fill several times that; noise a colour test takes for paint on a plain
    dark shirt or black hair lies where no line of any colour shows."""
    import cv2

    return cv2.blur(np.asarray(lines, np.float32), (window_px, window_px)) >= min_share


def _half_contrast(fg: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """(H, W) uint8 the mask fg re-cut near its edge where dist (H, W) (colour distance from
    the wall) is half the head's contrast just inside (a local mean over the band 1-4 px in).

    A fixed threshold cuts the blurred edge where it has risen by that many levels, outside
    its middle: with a 50-level step, 12 levels and the photos' blur, ~1 px out, which the
    fit then reads as a fatter head (0.6 mm at 1000 x 750 px)."""
    import cv2

    k = lambda r: cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))  # noqa: E731
    band = (cv2.erode(fg, k(1)) & ~cv2.erode(fg, k(4))).astype(np.float32)
    w = cv2.GaussianBlur(band, (0, 0), 6.0)
    c = cv2.GaussianBlur(dist * band, (0, 0), 6.0) / np.maximum(w, 1e-6)
    zone = (cv2.dilate(fg, k(3)) > 0) & (cv2.erode(fg, k(3)) == 0) & (w > 1e-3)
    out = fg.copy()
    out[zone] = dist[zone] > 0.5 * c[zone]
    return out


def background(im: np.ndarray, border_px: int = 12) -> np.ndarray:
    """(H, W, 3) float32 the wall behind the head: a quadratic in x, y per channel fitted to
    a border_px strip round the image (H, W, 3) float.  The wall is plain but lit unevenly
    (20 levels top to bottom in the synthetic photos), as much as a shaded jaw differs from
    it, so one colour would cut the jaw off."""
    H, W = im.shape[:2]
    m = np.zeros((H, W), bool)
    m[:border_px], m[-border_px:], m[:, :border_px], m[:, -border_px:] = True, True, True, True
    ys, xs = np.nonzero(m)
    pick = slice(None, None, max(1, len(xs) // 20000))
    ys, xs = ys[pick], xs[pick]

    def basis(x, y):
        x, y = x / W - 0.5, y / H - 0.5
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=-1)

    import cv2

    A, y = basis(xs.astype(float), ys.astype(float)), im[ys, xs]
    # started from the upper half: shoulders and a shirt may fill the bottom edge and the
    # lower sides, but above them a head photo shows wall
    keep = ys < H / 2
    for _ in range(4):
        # refitted without what sticks out (a board or a shoulder at the edge)
        c, *_ = np.linalg.lstsq(A[keep], y[keep], rcond=None)
        r = np.linalg.norm(A @ c - y, axis=1)
        keep = r < max(6.0, 3.0 * float(np.median(r[keep])))
    # smooth: evaluated on an 8x coarser grid and enlarged
    gy, gx = np.mgrid[0:H:8, 0:W:8].astype(np.float64)
    small = (basis(gx + 3.5, gy + 3.5) @ c).astype(np.float32)
    return cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)


def smooth_mask(mask: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """(H, W) float32 the mask blurred by sigma px: its 0.5 level is the outline at sub-pixel
    precision (the binary mask alone would quantise it to whole pixels)."""
    import cv2

    return cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma)


def _raycaster(V: np.ndarray, F: np.ndarray):
    import open3d as o3d

    rs = o3d.t.geometry.RaycastingScene()
    rs.add_triangles(V.astype(np.float32), F.astype(np.uint32))
    return rs


def _pixel_rays(camera, uv: np.ndarray) -> np.ndarray:
    """(K, 6) float32 rays (origin, unit direction) through pixels uv (K, 2)."""
    d = np.linalg.solve(camera.K, np.vstack([uv.T, np.ones(len(uv))])).T @ camera.R
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.concatenate([np.repeat(camera.center[None], len(uv), 0), d], axis=1).astype(np.float32)


def contour_vertices(camera, V: np.ndarray, N: np.ndarray, occluder, allowed: np.ndarray,
                     max_cos: float = 0.3, max_inside_px: float = 2.5, step_px: float = 0.25):
    """Face vertices on the model's outer silhouette in ``camera``.

    V (n, 3), N (n, 3) unit normals of the Face (board frame); occluder (Vo (m, 3), Fo (f, 3))
    the whole head in the same frame (its silhouette is what the photo's outline is);
    allowed (n,) bool vertices that may take part.  returns idx (k,) int64, uv (k, 2) px,
    n2 (k, 2) unit outward direction of the silhouette in the image, and inside (k,) px how
    far the model's own silhouette lies beyond the vertex along n2 (the vertices are a band
    along the contour, not on it: moving a vertex by the full image offset would inflate
    the head by that band's width)."""
    import open3d as o3d

    d = camera.center - V
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    uv, depth = camera.project(V)
    inside = (uv[:, 0] > 2) & (uv[:, 0] < camera.width - 3) & (uv[:, 1] > 2) & (uv[:, 1] < camera.height - 3)
    cand = np.flatnonzero(allowed & (np.abs((N * d).sum(axis=1)) < max_cos) & inside & (depth > 0))
    empty = np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    if len(cand) == 0:
        return empty
    # the normal at a contour point is across the view ray, so its image is the outward normal
    n2 = camera.project(V[cand] + N[cand])[0] - uv[cand]
    n2 /= np.maximum(np.linalg.norm(n2, axis=1, keepdims=True), 1e-9)
    # rays every step px outwards: where the first misses the whole head is the model's
    # silhouette; none missing means the vertex is inside it (behind an ear, under hair)
    # (from 1 px inside: the ray through the vertex itself grazes the surface, hit or not)
    s = np.arange(-1.0, max_inside_px + step_px / 2, step_px)
    P = uv[cand][:, None, :] + s[None, :, None] * n2[:, None, :]
    rays = _pixel_rays(camera, P.reshape(-1, 2))
    miss = ~np.isfinite(_raycaster(*occluder).cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy())
    miss = miss.reshape(len(cand), len(s))
    on = miss.any(axis=1) & ~miss[:, 0]
    first = np.argmax(miss, axis=1)
    sil = np.where(on, s[first] - step_px / 2, np.nan)
    if not on.any():
        return empty
    return cand[on], uv[cand[on]], n2[on], sil[on]


def outline_offsets(smooth: np.ndarray, uv: np.ndarray, n2: np.ndarray, max_px: float = 15.0,
                    step_px: float = 0.5) -> np.ndarray:
    """(k,) signed px from uv (k, 2) along n2 (k, 2) to the outline of the smoothed mask
    (H, W) float (its 0.5 level, crossed from inside to outside); the crossing nearest to uv
    within max_px, NaN where there is none."""
    from scipy.ndimage import map_coordinates

    s = np.arange(-max_px, max_px + step_px / 2, step_px)
    P = uv[:, None, :] + s[None, :, None] * n2[:, None, :]
    m = map_coordinates(smooth, [P[..., 1].ravel(), P[..., 0].ravel()], order=1, mode="constant",
                        cval=0.0).reshape(P.shape[:2])
    a, b = m[:, :-1], m[:, 1:]
    cross = (a >= 0.5) & (b < 0.5)
    frac = (a - 0.5) / np.maximum(a - b, 1e-9)
    pos = np.where(cross, s[None, :-1] + frac * step_px, np.inf)
    k = np.argmin(np.abs(pos), axis=1)
    out = pos[np.arange(len(uv)), k]
    return np.where(np.isfinite(out), out, np.nan)


def outline_constraints(cams: dict, outlines: dict, V: np.ndarray, N: np.ndarray, occluder, allowed: np.ndarray,
                        max_px: float = 15.0):
    """Ray constraints that put the model's occluding contour on both photos' outlines.

    cams {view: Camera}; outlines {view: Outline}; V (n, 3), N (n, 3)
    the current Face; occluder (Vo, Fo) the whole current head; allowed (n,) bool.
    returns vertex idx (K,) int64, target (K, 3) (the point on the outline pixel's ray
    nearest the vertex), ray (K, 3) unit, and {view: (k_v,) |offset| px} of the matched ones."""

    idx, tgt, ray, off = [], [], [], {}
    for v, cam in cams.items():
        i, uv, n2, s = outline_matches(cam, outlines[v], V, N, occluder, allowed, max_px)
        ok = np.isfinite(s)
        off[v] = np.abs(s[ok])
        if not ok.any():
            continue
        p, d = ray_constraints(cam, uv[ok] + s[ok, None] * n2[ok], V[i[ok]])
        idx.append(i[ok])
        tgt.append(p)
        ray.append(d)
    if not idx:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), off
    return np.concatenate(idx), np.concatenate(tgt), np.concatenate(ray), off


def outline_matches(cam, outline: Outline, V, N, occluder, allowed, max_px):
    """Contour vertices (idx, uv, n2 as :func:`contour_vertices`) of the Face V (n, 3),
    N (n, 3) in ``cam`` and the offsets (k,) px
    from the model's silhouette to the photo's outline along n2, NaN where no outline is
    found or the outline point is not trusted."""
    i, uv, n2, sil = contour_vertices(cam, V, N, occluder, allowed)
    s = outline_offsets(outline.smooth, uv, n2, max_px)
    q = np.round(uv + np.nan_to_num(s)[:, None] * n2).astype(np.int64)
    s = s - sil             # image outline relative to the model's silhouette there
    H, W = outline.trusted.shape
    inside = (q[:, 0] >= 0) & (q[:, 0] < W) & (q[:, 1] >= 0) & (q[:, 1] < H)
    ok = np.zeros(len(q), bool)
    ok[inside] = outline.trusted[q[inside, 1], q[inside, 0]]
    return i, uv, n2, np.where(ok, s, np.nan)


def outline_distance(cams: dict, outlines: dict, V: np.ndarray, N: np.ndarray, occluder, allowed: np.ndarray,
                     max_px: float = 30.0) -> dict:
    """{view: {'median': px, 'p95': px, 'n': count}}: how far the model's silhouette (its
    contour vertices, see :func:`contour_vertices`) lies from each photo's outline."""
    out = {}
    for v, cam in cams.items():
        s = np.abs(outline_matches(cam, outlines[v], V, N, occluder, allowed, max_px)[3])
        s = s[np.isfinite(s)]
        out[v] = {"median": float(np.median(s)) if len(s) else None,
                  "p95": float(np.percentile(s, 95)) if len(s) else None, "n": int(len(s))}
    return out


def photo_outlines(images: dict, boards: dict, board_settings, dets: dict) -> dict:
    """{view: Outline} of the photos {view: (H, W, 3) uint8}, cutting out each view's board
    (boards {view: BoardView}) and keeping the component with that view's paint (dets
    {view: GridDetection})."""

    sq = board_spec(board_settings).square_mm
    return {v: photo_outline(img, board_quad_px(boards[v].camera, boards[v].obj, sq), dets[v].mask)
            for v, img in images.items()}


def outline_terms(cams: dict, outlines: dict, V: np.ndarray, F: np.ndarray, occluder, allowed: np.ndarray,
                  weight: float, max_px: float = 15.0):
    """(idx (k,), target (k, 3), ray (k, 3), weight (k,)) for the deformation, or None when
    weight is 0; V (n, 3), F (f, 3) the current Face, occluder and allowed as for
    :func:`outline_constraints`."""

    if weight <= 0:
        return None
    i, p, d, _ = outline_constraints(cams, outlines, V, vertex_normals(V, F), occluder, allowed, max_px)
    return i, p, d, np.full(len(i), weight)


def away_from_parts(V: np.ndarray, occ_V: np.ndarray, occ_F: np.ndarray, face_rows: np.ndarray,
                    min_mm: float = 5.0) -> np.ndarray:
    """(n,) bool Face vertices V (n, 3) farther than min_mm from every other part of the head
    (occ_V (m, 3), occ_F (f, 3) the whole head, face_rows (n,) its Face rows).  Near the
    hair's edge the photo's outline is the subject's hair, whose thickness and reach the
    generic hair does not know: a temple held there is pulled out by the hair's thickness."""

    other = ~np.isin(occ_F, face_rows).any(axis=1)
    if not other.any():
        return np.ones(len(V), bool)
    return point_to_surface(V, occ_V, occ_F[other])[0] > min_mm


def outline_only_deform(cams: dict, outlines: dict, rest: np.ndarray, V: np.ndarray, F: np.ndarray, occluder,
                        allowed: np.ndarray, max_px: float, stiffness: float, anchor: float) -> np.ndarray:
    """(n, 3) the Face deformed from rest (n, 3) so that the contour of V (n, 3) (triangles
    F (f, 3)) meets both photos' outlines, with no grid (before the first labels); V itself
    when the outline gives too little (fewer than 20 points, or one view without any: each
    view's rays leave its own depth free).  Every vertex is held to rest with weight anchor
    (against 1 per outline point): the outline leaves affine motions free (a turn about the
    vertical moves the jaw along the front rays and the profile along the side rays) and the
    biharmonic energy does not see them."""

    idx, tgt, ray, off = outline_constraints(cams, outlines, V, vertex_normals(V, F), occluder, allowed, max_px)
    if len(idx) < 20 or any(len(o) == 0 for o in off.values()):
        return V
    n = len(rest)
    return deform(rest, F, np.concatenate([idx, np.arange(n)]), np.concatenate([tgt, rest]),
                  np.concatenate([ray, np.zeros((n, 3))]),
                  np.concatenate([np.ones(len(idx)), np.full(n, anchor)]), stiffness)
