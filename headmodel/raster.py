"""Pure-numpy z-buffer rasterizer and shader behind :mod:`headmodel.render` (backend 'numpy').

Rasterization makes every (triangle, pixel in its bounding box) candidate at once with
``np.repeat``, keeps those whose pixel centre lies inside the triangle, and resolves
visibility with ``np.maximum.at`` on the inverse depth, which interpolates linearly in
screen space.  Triangles are processed in chunks so the candidate arrays stay bounded.
Output is deterministic: the same inputs give the same bytes.

Conventions are those of :class:`headmodel.render.Camera`: pixel (col i, row j) has its
centre at (i, j); image y grows downwards.
"""

from __future__ import annotations

import numpy as np

from headmodel._raster_kernel import raster_loop
from headmodel._shade_kernel import ShadeInputs, shade_pixels

__all__ = ["rasterize", "surface_weights", "shade", "sample_texture", "render"]

# Candidates per chunk: ~2M keeps the temporaries near 100 MB.
_CHUNK = 2_000_000
_INSIDE_EPS = 1e-9

# Lighting: a key light above-left of the camera, a weak fill from the camera itself,
# and a little Blinn-Phong specular so curvature reads on untextured heads.
_KEY_CAM = np.array([-0.35, -0.45, -1.0]) / np.linalg.norm([-0.35, -0.45, -1.0])
_AMBIENT, _KEY, _FILL, _SPECULAR, _SHININESS = 0.28, 0.62, 0.18, 0.12, 24.0


def rasterize(xy: np.ndarray, inv_z: np.ndarray, F: np.ndarray, width: int, height: int, *,
              compiled: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Nearest triangle per pixel.

    xy       : (N, 2) float64 pixel coordinates of the vertices
    inv_z    : (N,) float64, 1 / camera depth; <= 0 marks a vertex at or behind the camera
               (its triangles are dropped, not clipped)
    F        : (T, 3) int64
    compiled : the numba loop (:mod:`headmodel._raster_kernel`); False: the pure-numpy
               candidate arrays, the reference it reproduces bit for bit
    returns tri (H*W,) int64 (-1 where empty) and bary (H*W, 3) float64 screen-space
    barycentrics of the pixel centre in that triangle.
    """
    if compiled:
        tri_buf, bary = _zbuffer(xy, inv_z, F, width, height)
        return tri_buf, np.column_stack([1.0 - bary[:, 0] - bary[:, 1], bary])
    n_pix = width * height
    best = np.full(n_pix, -np.inf)
    tri_buf = np.full(n_pix, -1, dtype=np.int64)
    bary = np.zeros((n_pix, 2))
    setup = _triangle_setup(xy, inv_z, F, width, height)
    ids, box, coef, counts = setup if setup is not None else (np.zeros(0, np.int64),) * 4
    ends = np.cumsum(counts)
    lo = 0
    while lo < len(ids):
        start = ends[lo] - counts[lo]
        hi = max(int(np.searchsorted(ends, start + _CHUNK, side="right")), lo + 1)
        _raster_chunk(slice(lo, hi), ids, box, coef, counts, width, best, tri_buf, bary)
        lo = hi
    b0 = 1.0 - bary[:, 0] - bary[:, 1]
    return tri_buf, np.column_stack([b0, bary])


def _zbuffer(xy, inv_z, F, width, height) -> tuple[np.ndarray, np.ndarray]:
    """The compiled loop's (tri (H*W,), (b1, b2) (H*W, 2)) buffers."""
    n_pix = width * height
    tri_buf = np.full(n_pix, -1, dtype=np.int64)
    b12 = np.zeros((n_pix, 2))
    raster_loop(xy, inv_z, F, width, height, _INSIDE_EPS, np.full(n_pix, -np.inf), tri_buf, b12)
    return tri_buf, b12


def _triangle_setup(xy, inv_z, F, width, height):
    """Per-triangle bounding boxes and the affine maps pixel -> (b1, b2, 1/z)."""
    if len(F) == 0:
        return None
    p0, p1, p2 = xy[F[:, 0]], xy[F[:, 1]], xy[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    w = inv_z[F]
    pts = np.stack([p0, p1, p2], axis=1)
    with np.errstate(invalid="ignore"):
        lo = np.ceil(pts.min(axis=1))
        hi = np.floor(pts.max(axis=1))
    ok = (np.abs(det) > 1e-12) & (w > 0).all(axis=1) & np.isfinite(pts).all(axis=(1, 2))
    lo = np.clip(np.nan_to_num(lo), 0, [width - 1, height - 1])
    hi = np.clip(np.nan_to_num(hi), -1, [width - 1, height - 1])
    ok &= (hi >= lo).all(axis=1)
    ids = np.flatnonzero(ok)
    if len(ids) == 0:
        return None
    lo, hi, det, e1, e2, p0, w = lo[ids], hi[ids], det[ids], e1[ids], e2[ids], p0[ids], w[ids]
    n = (hi - lo + 1).astype(np.int64)
    box = np.column_stack([lo.astype(np.int64), n[:, 0]])   # xmin, ymin, nx
    coef = np.column_stack([
        p0, e2[:, 1] / det, -e2[:, 0] / det, -e1[:, 1] / det, e1[:, 0] / det,
        w[:, 0], w[:, 1] - w[:, 0], w[:, 2] - w[:, 0]])
    return ids, box, coef, n[:, 0] * n[:, 1]


def _raster_chunk(sl, ids, box, coef, counts, width, best, tri_buf, bary):
    cnt = counts[sl]
    local = np.repeat(np.arange(len(cnt)), cnt)
    offs = np.arange(len(local)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    b = box[sl]
    nx = b[local, 2]
    dy = offs // nx
    px = b[local, 0] + (offs - dy * nx)
    py = b[local, 1] + dy
    c = coef[sl]
    rx = px - c[local, 0]
    ry = py - c[local, 1]
    b1 = c[local, 2] * rx + c[local, 3] * ry
    b2 = c[local, 4] * rx + c[local, 5] * ry
    inside = np.flatnonzero((b1 >= -_INSIDE_EPS) & (b2 >= -_INSIDE_EPS)
                            & (b1 + b2 <= 1.0 + _INSIDE_EPS))
    b1, b2, local = b1[inside], b2[inside], local[inside]
    w = c[local, 6] + c[local, 7] * b1 + c[local, 8] * b2
    pix = py[inside] * width + px[inside]
    np.maximum.at(best, pix, w)
    # ties (shared edges) go to the last candidate written: fixed order, so deterministic
    win = np.flatnonzero(w >= best[pix])
    pix = pix[win]
    tri_buf[pix] = ids[sl][local[win]]
    bary[pix, 0] = b1[win]
    bary[pix, 1] = b2[win]


def shade(V: np.ndarray, normals: np.ndarray, albedo: np.ndarray,
          eye: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Two-sided per-pixel Lambert + Blinn-Phong shading of visible surface points.

    V, normals : (M, 3) world positions and interpolated (unnormalised) normals
    albedo     : (M, 3) float64 in [0, 1]
    eye        : (3,) camera centre; R (3, 3) world -> camera rotation (places the key light)
    returns (M, 3) float64 in [0, 1]
    """
    n = _unit(normals)
    v = _unit(eye - V)
    # meshes are not guaranteed to be consistently oriented, so light the side we see
    n = np.where((np.einsum("ij,ij->i", n, v) < 0)[:, None], -n, n)
    key = R.T @ _KEY_CAM
    ndl = np.clip(n @ key, 0.0, None)
    ndv = np.clip(np.einsum("ij,ij->i", n, v), 0.0, None)
    h = _unit(v + key)
    spec = np.clip(np.einsum("ij,ij->i", n, h), 0.0, None) ** _SHININESS * (ndl > 0)
    light = _AMBIENT + _KEY * ndl + _FILL * ndv
    return np.clip(albedo * light[:, None] + _SPECULAR * spec[:, None], 0.0, 1.0)


def sample_texture(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping (VRML repeatS/repeatT) lookup.

    texture : (H, W, 3) uint8, row 0 the image top
    uv      : (M, 2) float64; (0, 0) is the image's bottom-left corner, (1, 1) its top-right
    returns (M, 3) float64 in [0, 1]
    """
    th, tw = texture.shape[:2]
    x = uv[:, 0] * tw - 0.5
    y = (1.0 - uv[:, 1]) * th - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0 = x0.astype(np.int64) % tw
    y0 = y0.astype(np.int64) % th
    x1, y1 = (x0 + 1) % tw, (y0 + 1) % th
    # gather the four texels before converting: a whole 2k texture per frame costs more
    def texel(yy, xx):
        return texture[yy, xx].astype(np.float64)

    top = texel(y0, x0) * (1 - fx) + texel(y0, x1) * fx
    bottom = texel(y1, x0) * (1 - fx) + texel(y1, x1) * fx
    return (top * (1 - fy) + bottom * fy) / 255.0


def surface_weights(tri: np.ndarray, bary: np.ndarray, inv_z: np.ndarray, F: np.ndarray):
    """What :func:`rasterize` saw, ready to interpolate vertex attributes with.

    tri (H*W,) triangle per pixel or -1, bary (H*W, 3) screen-space weights, inv_z (N,) 1/depth
    per vertex, F (T, 3) -> (hit (m,) covered pixel indices, t (m,) their triangles, corners
    (m, 3) vertex ids, w (m, 3) perspective-correct barycentric weights): an attribute A (N, k)
    at the pixels is ``np.einsum("mk,mkj->mj", w, A[corners])``.
    """
    hit = np.flatnonzero(tri >= 0)
    t = tri[hit]
    corners = F[t]
    w = bary[hit] * inv_z[corners]
    w /= w.sum(axis=1, keepdims=True)
    return hit, t, corners, w


def _unit(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)


def render(V, F, camera, vertex_albedo, corner_uv, tex_id, textures, background, normals, *,
           compiled: bool = True) -> np.ndarray:
    """Rasterize + shade one batch of triangles (all shapes of a scene concatenated).

    V (N, 3) world points, F (T, 3) int64, vertex_albedo (N, 3) float [0, 1],
    corner_uv (T, 3, 2) or None, tex_id (T,) int64 index into ``textures`` (-1: none),
    textures list of (h, w, 3) uint8, background (3,) float, normals (N, 3).
    compiled : the numba passes (:mod:`headmodel._raster_kernel`, :mod:`headmodel._shade_kernel`);
               False: the numpy reference (at most one grey level apart on a few pixels)
    returns (H, W, 3) uint8
    """
    W, H = camera.width, camera.height
    xy, depth = camera.project(V)
    inv_z = np.divide(1.0, depth, out=np.zeros_like(depth), where=depth > camera.near)
    if compiled:
        tri, b12 = _zbuffer(xy, inv_z, F, W, H)
        out = np.empty((H * W, 3), dtype=np.uint8)
        out[:] = _to_uint8(np.asarray(background, dtype=np.float64))
        light = np.array([_AMBIENT, _KEY, _FILL, _SPECULAR, _SHININESS])
        shade_pixels(tri, b12, ShadeInputs(V, F, inv_z, normals, vertex_albedo, corner_uv, tex_id, textures,
                                            camera.center, camera.R.T @ _KEY_CAM, light), out)
        return out.reshape(H, W, 3)
    tri, bary = rasterize(xy, inv_z, F, W, H, compiled=False)
    img = np.empty((H * W, 3))
    img[:] = np.asarray(background, dtype=np.float64)
    hit, t, corners, bp = surface_weights(tri, bary, inv_z, F)
    if len(hit) == 0:
        return _to_uint8(img.reshape(H, W, 3))
    P = np.einsum("mk,mkj->mj", bp, V[corners])
    N = np.einsum("mk,mkj->mj", bp, normals[corners])
    albedo = np.einsum("mk,mkj->mj", bp, vertex_albedo[corners])
    if corner_uv is not None and textures:
        for k, tex in enumerate(textures):
            sel = np.flatnonzero(tex_id[t] == k)
            if len(sel):
                uv = np.einsum("mk,mkj->mj", bp[sel], corner_uv[t[sel]])
                albedo[sel] = sample_texture(tex, uv)
    img[hit] = shade(P, N, albedo, camera.center, camera.R)
    return _to_uint8(img.reshape(H, W, 3))


def _to_uint8(img: np.ndarray) -> np.ndarray:
    return np.round(np.clip(img, 0.0, 1.0) * 255.0).astype(np.uint8)
