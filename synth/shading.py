"""Picture formation of the synthetic photos: rasterize, texture, light, blur, noise.

The head renderer (:mod:`headmodel.render`) has one fixed studio light; a photo needs a
light that changes from subject to subject and stays put between the front and the side
view, so this module reuses only the rasterizer (:func:`headmodel.raster.rasterize`) and
shades by itself: Lambert from one coloured key light fixed in the world, an ambient term,
a weak fill from the camera (on-camera flash) and a little specular.  With ``shadows``
(:mod:`synth.shadows`) the key light's Lambert and specular terms are scaled by the share of
the light each point sees past the meshes; ambient and fill cast none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.image_sampling import sample_bilinear, texture_pixels
from synth.shadows import Shadows, key_light_visibility
from headmodel.geometry import vertex_normals
from headmodel.raster import rasterize, surface_weights

__all__ = ["Light", "PhotoPart", "Frame", "rasterize_parts", "shade_frame", "finish"]


@dataclass(frozen=True)
class Light:
    """direction (3,) unit, world, pointing from the scene to the key light; colour (3,)."""

    direction: tuple[float, float, float]
    color: tuple[float, float, float]
    key: float
    ambient: float
    fill: float
    specular: float


@dataclass
class PhotoPart:
    """One mesh of a photo, world coordinates.

    V (N, 3) float64, F (T, 3) int64, corner_uv (T, 3, 2) float64 or None,
    texture (h, w, 3) uint8 or None, color (3,) float used without a texture,
    paint (h, w) uint8 (255 = full) or None: grid paint coverage in the texture's pixels
    plane: (pose (4, 4), (x0, x1, y0, y1)) for a flat rectangle traced exactly (V, F unused)
    """

    V: np.ndarray
    F: np.ndarray
    corner_uv: np.ndarray | None = None
    texture: np.ndarray | None = None
    color: tuple[float, float, float] = (0.8, 0.8, 0.8)
    paint: np.ndarray | None = None
    plane: tuple | None = None
    shine: float = 1.0
    """Specular factor (0: matte paper)."""


@dataclass
class Frame:
    """What the rasterizer saw: per covered pixel its part, triangle and surface point.

    pixel (M,) flat pixel index, part (M,) int64, tri (M,) int64 triangle within the part,
    P (M, 3) world point, N (M, 3) interpolated normal, uv (M, 2) texture coordinate
    (zeros without a texture), depth (H, W) float64 (inf where empty)
    """

    width: int
    height: int
    pixel: np.ndarray
    part: np.ndarray
    tri: np.ndarray
    P: np.ndarray
    N: np.ndarray
    uv: np.ndarray
    depth: np.ndarray


def rasterize_parts(parts: list[PhotoPart], camera) -> Frame:
    """Visible surface per pixel of ``camera`` (headmodel.camera.Camera) over all parts.

    Parts with a ``plane`` are traced exactly per pixel (ray-plane), the others go through
    the z-buffer rasterizer; the nearer surface wins each pixel.
    """
    meshes = [k for k, p in enumerate(parts) if p.plane is None]
    fr = _rasterize_meshes([parts[k] for k in meshes], camera)
    fr.part = np.asarray(meshes, dtype=np.int64)[fr.part] if len(meshes) else fr.part
    for k, p in enumerate(parts):
        if p.plane is not None:
            fr = _merge(fr, _trace_plane(p.plane, k, camera))
    return fr


def _rasterize_meshes(parts: list[PhotoPart], camera) -> Frame:
    W, H = camera.width, camera.height
    if not parts:
        e = np.zeros(0, np.int64)
        return Frame(W, H, e, e, e, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)), np.full((H, W), np.inf))
    offsets = np.cumsum([0] + [len(p.V) for p in parts])
    toff = np.cumsum([0] + [len(p.F) for p in parts])
    V = np.concatenate([p.V for p in parts])
    F = np.concatenate([p.F + o for p, o in zip(parts, offsets)])
    normals = np.concatenate([vertex_normals(p.V, p.F) for p in parts])
    cuv = np.concatenate([p.corner_uv if p.corner_uv is not None else np.zeros((len(p.F), 3, 2))
                          for p in parts])
    xy, depth = camera.project(V)
    inv_z = np.divide(1.0, depth, out=np.zeros_like(depth), where=depth > camera.near)
    tri, bary = rasterize(xy, inv_z, F, W, H)
    hit, t, corners, bp = surface_weights(tri, bary, inv_z, F)
    P = np.einsum("mk,mkj->mj", bp, V[corners])
    N = np.einsum("mk,mkj->mj", bp, normals[corners])
    uv = np.einsum("mk,mkj->mj", bp, cuv[t])
    part = np.searchsorted(toff, t, side="right") - 1
    dmap = np.full(W * H, np.inf)
    dmap[hit] = (P @ camera.R.T + camera.t)[:, 2]
    return Frame(W, H, hit, part, t - toff[part], P, N, uv, dmap.reshape(H, W))


def _trace_plane(plane, k: int, camera) -> Frame:
    """Pixels of a textured rectangle: plane = (pose (4, 4) frame -> world, (x0, x1, y0, y1) mm).

    uv: x0 -> u 0, x1 -> u 1; y0 -> v 1, y1 -> v 0 (the frame's y runs down the picture).
    """
    pose, (x0, x1, y0, y1) = plane
    W, H = camera.width, camera.height
    corners = np.array([[x, y, 0.0, 1.0] for x in (x0, x1) for y in (y0, y1)]) @ pose.T
    uv, d = camera.project(corners[:, :3])
    e = np.zeros(0, np.int64)
    empty = Frame(W, H, e, e, e, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)), np.full((H, W), np.inf))
    if (d <= camera.near).any():
        return empty
    c0, r0 = np.maximum(np.floor(uv.min(axis=0)).astype(int), 0)
    c1, r1 = np.minimum(np.ceil(uv.max(axis=0)).astype(int), [W - 1, H - 1])
    if c1 < c0 or r1 < r0:
        return empty
    rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
    pix = np.stack([cc.ravel(), rr.ravel(), np.ones(cc.size)], axis=1).astype(np.float64)
    rays = pix @ np.linalg.inv(camera.K).T @ camera.R           # world directions (unnormalised)
    n, o, eye = pose[:3, 2], pose[:3, 3], camera.center
    t = ((o - eye) @ n) / (rays @ n)
    X = eye + t[:, None] * rays
    local = (X - o) @ pose[:3, :3]
    inside = (t > 0) & (local[:, 0] >= x0) & (local[:, 0] <= x1) & (local[:, 1] >= y0) & (local[:, 1] <= y1)
    X, local = X[inside], local[inside]
    pixel = (rr.ravel() * W + cc.ravel())[inside]
    uvp = np.stack([(local[:, 0] - x0) / (x1 - x0), 1.0 - (local[:, 1] - y0) / (y1 - y0)], axis=1)
    depth = np.full(W * H, np.inf)
    depth[pixel] = (X @ camera.R.T + camera.t)[:, 2]
    m = len(pixel)
    return Frame(W, H, pixel, np.full(m, k, np.int64), np.zeros(m, np.int64), X, np.tile(-n, (m, 1)), uvp,
                 depth.reshape(H, W))


def _merge(a: Frame, b: Frame) -> Frame:
    """Per pixel the nearer of two frames."""
    da, db = a.depth.reshape(-1), b.depth.reshape(-1)
    keep_a = da[a.pixel] <= db[a.pixel]
    keep_b = db[b.pixel] < da[b.pixel]
    cat = lambda x, y: np.concatenate([x[keep_a], y[keep_b]])  # noqa: E731
    return Frame(a.width, a.height, cat(a.pixel, b.pixel), cat(a.part, b.part), cat(a.tri, b.tri),
                 cat(a.P, b.P), cat(a.N, b.N), cat(a.uv, b.uv), np.minimum(a.depth, b.depth))


def shade_frame(frame: Frame, parts: list[PhotoPart], camera, light: Light, background: np.ndarray,
                paint_color: np.ndarray, *, shadows: Shadows | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Linear-light picture and paint coverage.

    background : linear colour in [0, 1] broadcastable to (H, W, 3) (e.g. (H, 1, 3) rows)
    paint_color (3,) sRGB float
    shadows    : the key light's cast shadows (None: none, shading by the normal alone)
    returns image (H, W, 3) float32 linear in [0, 1] and paint (H, W) float32 coverage
    """
    M = len(frame.pixel)
    albedo = np.empty((M, 3))
    paint = np.zeros(M)
    for k, p in enumerate(parts):
        sel = np.flatnonzero(frame.part == k)
        if not len(sel):
            continue
        if p.texture is not None:
            albedo[sel] = sample_bilinear(p.texture, *texture_pixels(frame.uv[sel], p.texture.shape)) / 255.0
        else:
            albedo[sel] = np.asarray(p.color)
        albedo[sel] **= 2.2       # textures and colours are sRGB; light adds up linearly
        if p.paint is not None:
            paint[sel] = sample_bilinear(p.paint, *texture_pixels(frame.uv[sel], p.paint.shape)) / 255.0
    albedo = albedo * (1 - paint[:, None]) + paint[:, None] * np.asarray(paint_color) ** 2.2
    n = _unit(frame.N)
    v = _unit(camera.center - frame.P)
    ndv = np.einsum("ij,ij->i", n, v)
    n = np.where((ndv < 0)[:, None], -n, n)
    ndv = np.abs(ndv)
    key = np.asarray(light.direction, dtype=np.float64)
    ndl = np.clip(n @ key, 0.0, None)
    h = _unit(v + key)
    spec = np.clip(np.einsum("ij,ij->i", n, h), 0.0, None) ** 30 * (ndl > 0)
    if shadows is not None:
        seen = key_light_visibility(shadows.meshes, frame.P, n, key, radius_deg=shadows.radius_deg,
                                    rays=shadows.rays, pixel=frame.pixel)
        ndl, spec = ndl * seen, spec * seen
    col = np.asarray(light.color)
    shine = np.array([p.shine for p in parts])[frame.part] if parts else np.zeros(0)
    rgb = albedo * (light.ambient + light.key * ndl[:, None] * col + light.fill * ndv[:, None])
    rgb += (light.specular * shine * spec)[:, None] * col
    img = np.empty((frame.height, frame.width, 3), np.float32)
    img[:] = background
    flat = img.reshape(-1, 3)
    flat[frame.pixel] = np.clip(rgb, 0.0, 1.0)
    cover = np.zeros(frame.width * frame.height, np.float32)
    cover[frame.pixel] = paint
    return img, cover.reshape(frame.height, frame.width)


def finish(image: np.ndarray, rng: np.random.Generator, blur_sigma: float, noise_sigma: float) -> np.ndarray:
    """Lens blur (Gaussian, pixels), sRGB encoding and sensor noise (8-bit levels) -> uint8.

    image (H, W, 3) float32 linear in [0, 1] -> (H, W, 3) uint8.  The noise comes from
    OpenCV's generator seeded from ``rng``, so it is deterministic and cheap.
    """
    import cv2

    img = np.ascontiguousarray(image, dtype=np.float32)
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    np.multiply(img, _LUT_N, out=img)
    np.clip(img, 0, _LUT_N, out=img)
    out = _SRGB_LUT[(img + 0.5).astype(np.uint16)]
    noise = np.empty_like(out)
    cv2.setRNGSeed(int(rng.integers(0, 2 ** 31 - 1)))
    cv2.randn(noise, 0.0, float(noise_sigma))
    out += noise
    out += 0.5
    np.clip(out, 0, 255, out=out)
    return out.astype(np.uint8)


# linear -> sRGB 8-bit levels, tabulated finely enough that quantisation stays below noise
_LUT_N = 8191
_lin = np.linspace(0.0, 1.0, _LUT_N + 1)
_SRGB_LUT = (255.0 * np.where(_lin <= 0.0031308, 12.92 * _lin, 1.055 * _lin ** (1 / 2.4) - 0.055)).astype(np.float32)


def _unit(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)
