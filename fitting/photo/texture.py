"""The Face's texture from the two photos: skin, not paint.

1. Every texel of the Face's texture layout is traced back to its 3-D point and normal on
   the fitted Face (rasterizing the UV triangles: triangle and barycentric per texel).
2. The painted grid is removed from each photo first: ``cv2.inpaint`` (Telea) over the
   detected paint, grown by a pixel or two for the anti-aliased line borders.
3. Each texel takes each photo's colour where that camera sees the point (facing it and the
   first surface hit along the ray), weighted by the squared cosine of the viewing angle, so
   the front photo gives the face and the side photo the cheek, ear and temple, with a
   smooth hand-over between them.
4. Texels no photo sees (under the chin, behind the ears, the top of the head) are filled
   smoothly from the seen ones (inpainting in texture space), as are the gaps between UV
   islands, so texture filtering at seams stays on skin.
Texel centres follow the rest of the project: x = u * size - 0.5, row = (1 - v) * size - 0.5.
"""

from __future__ import annotations

import numpy as np

from fitting.photo.grid_detect import paint_mask
from fitting.photo.projection import visible
from headmodel.geometry import vertex_normals

__all__ = ["texel_surface", "remove_paint", "photo_texture", "texel_colors_at_vertices"]


def texel_surface(tex_points: np.ndarray, tex_tris: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Which triangle covers each texel, and where in it.

    tex_points (T, 2) uv in [0, 1]; tex_tris (F, 3) int64 into tex_points
    returns tri (size, size) int64 (-1 uncovered) and bary (size, size, 3) float64"""
    P = np.stack([tex_points[:, 0] * size - 0.5, (1.0 - tex_points[:, 1]) * size - 0.5], axis=1)[tex_tris]
    tri = np.full(size * size, -1, np.int64)
    bary = np.zeros((size * size, 3))
    lo = np.clip(np.floor(P.min(axis=1)), 0, size - 1).astype(np.int64)
    hi = np.clip(np.ceil(P.max(axis=1)), 0, size - 1).astype(np.int64)
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    for chunk in np.array_split(np.arange(len(P)), max(1, int((nx * ny).sum() // 2_000_000) + 1)):
        n = nx[chunk] * ny[chunk]
        t = np.repeat(chunk, n)
        k = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        x = lo[t, 0] + k % nx[t]
        y = lo[t, 1] + k // nx[t]
        a, b, c = P[t, 0], P[t, 1], P[t, 2]
        den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        ok = np.abs(den) > 1e-12
        den = np.where(ok, den, 1.0)
        w0 = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / den
        w1 = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / den
        w2 = 1.0 - w0 - w1
        inside = ok & (w0 >= -1e-6) & (w1 >= -1e-6) & (w2 >= -1e-6)
        pix = y[inside] * size + x[inside]
        tri[pix] = t[inside]
        bary[pix] = np.stack([w0, w1, w2], axis=1)[inside]
    return tri.reshape(size, size), bary.reshape(size, size, 3)


def remove_paint(image: np.ndarray, paint: np.ndarray, grow_px: int = 2) -> np.ndarray:
    """(H, W, 3) uint8 photo with the paint (H, W) bool inpainted (only the painted box is
    processed: inpainting is slow on whole photos)."""
    import cv2

    out = np.ascontiguousarray(image).copy()
    ys, xs = np.nonzero(paint)
    if len(xs) == 0:
        return out
    pad = 8 + grow_px
    H, W = paint.shape
    x0, x1 = max(0, xs.min() - pad), min(W, xs.max() + pad + 1)
    y0, y1 = max(0, ys.min() - pad), min(H, ys.max() + pad + 1)

    # the detection's mask is strict (clean centre lines); for removal take also the faint,
    # shaded and anti-aliased paint next to it
    k = 2 * grow_px + 1
    core = paint[y0:y1, x0:x1].astype(np.uint8)
    near = cv2.dilate(core, np.ones((9, 9), np.uint8)) > 0
    faint = paint_mask(out[y0:y1, x0:x1], contrast=8.0, rel_contrast=0.06, floor=-45.0, share=0.3) & near
    m = cv2.dilate((faint | (core > 0)).astype(np.uint8) * 255, np.ones((k, k), np.uint8))
    out[y0:y1, x0:x1] = cv2.inpaint(np.ascontiguousarray(out[y0:y1, x0:x1]), m, 3, cv2.INPAINT_TELEA)
    return out


def photo_texture(ifs, V: np.ndarray, cams: dict, images: dict, paint: dict | None = None,
                  size: int = 1024, min_cos: float = 0.25, grazing_cos: float = 0.45) -> np.ndarray:
    """(size, size, 3) uint8 texture of the Face IndexedFaceSet ``ifs`` (its tex_points /
    tex_index layout) from photos.

    V (n, 3) the fitted Face's vertices in the cameras' frame; cams {view: Camera};
    images {view: (H, W, 3) uint8 RGB}; paint {view: (H, W) bool} painted pixels to remove;
    a texel keeps photo colour when some camera sees it with cos > grazing_cos."""

    F = ifs.triangles()
    TF = ifs.tex_triangles()
    if TF is None:
        raise ValueError("the Face has no texture coordinates")
    tri, bary = texel_surface(ifs.tex_points, TF, size)
    cov = tri >= 0
    t, b = tri[cov], bary[cov]
    N = vertex_normals(V, F)
    X = np.einsum("nk,nkc->nc", b, V[F[t]])
    Nx = np.einsum("nk,nkc->nc", b, N[F[t]])
    Nx /= np.maximum(np.linalg.norm(Nx, axis=1, keepdims=True), 1e-12)
    acc = np.zeros((len(X), 3))
    wsum = np.zeros(len(X))
    wmax = np.zeros(len(X))
    for v, cam in cams.items():
        img = images[v] if paint is None or v not in paint else remove_paint(images[v], paint[v])
        seen = visible(cam, V, F, X, Nx, min_cos=min_cos, tol_mm=1.0)
        d = cam.center - X[seen]
        cos = (Nx[seen] * d).sum(axis=1) / np.linalg.norm(d, axis=1)
        uv, _ = cam.project(X[seen])
        col = _bilinear(img, uv[:, 0], uv[:, 1])
        w = cos ** 2
        acc[seen] += w[:, None] * col
        wsum[seen] += w
        wmax[seen] = np.maximum(wmax[seen], w)
    tex = np.zeros((size, size, 3), np.uint8)
    # texels seen only at a grazing angle sit on the silhouette, where the wall's colour
    # bleeds in: they are filled like unseen ones
    got = wmax > grazing_cos ** 2
    vals = np.zeros((len(X), 3))
    vals[got] = acc[got] / wsum[got, None]
    tex[cov] = np.clip(vals + 0.5, 0, 255).astype(np.uint8)
    known = np.zeros((size, size), bool)
    known[cov] = got
    return _fill(tex, known)


def _fill(tex: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Fill texels not ``known`` (H, W) bool smoothly: inpainting at a quarter of the size
    for the large unseen areas, then at full size for the rest."""
    import cv2

    if known.all() or not known.any():
        return tex
    s = tex.shape[0]
    small = cv2.resize(tex, (s // 4, s // 4), interpolation=cv2.INTER_AREA)
    ksmall = cv2.resize(known.astype(np.float32), (s // 4, s // 4), interpolation=cv2.INTER_AREA) > 0.99
    small = cv2.inpaint(small, (~ksmall).astype(np.uint8) * 255, 5, cv2.INPAINT_TELEA)
    big = cv2.resize(small, (s, s), interpolation=cv2.INTER_LINEAR)
    return np.where(known[..., None], tex, big).astype(np.uint8)


def texel_colors_at_vertices(ifs, tex: np.ndarray) -> np.ndarray:
    """(V, 3) float64 in [0, 1]: the texture (S, S, 3) uint8 at each vertex's first texture
    coordinate (for code that bakes vertex colours)."""
    idx = ifs.tex_index if ifs.tex_index is not None else ifs.face_index
    first = np.zeros(ifs.n_points, np.int64)
    first[ifs.face_index[::-1]] = idx[::-1]
    uv = ifs.tex_points[first]
    s = tex.shape[0]
    x = uv[:, 0] * s - 0.5
    y = (1.0 - uv[:, 1]) * s - 0.5
    return _bilinear(tex, x, y) / 255.0


def _bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(n, 3) float64 bilinear samples of img (H, W, 3) at pixel centres x, y (n,)."""
    import cv2

    n = len(x)
    w = 1024
    rows = max(1, -(-n // w))
    mx = np.zeros(rows * w, np.float32)
    my = np.zeros(rows * w, np.float32)
    mx[:n], my[:n] = np.ravel(x), np.ravel(y)
    out = cv2.remap(np.ascontiguousarray(img), mx.reshape(rows, w), my.reshape(rows, w), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(-1, 3)[:n].astype(np.float64)
