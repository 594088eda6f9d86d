"""Scene graph -> world-space triangle meshes with colours and textures, for the renderers."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from headmodel.scenegraph import IndexedFaceSet, Scene

__all__ = ["Part", "scene_parts", "load_texture", "tex_corners", "texture_image"]


def scene_parts(scene: Scene, base_dir, overrides: dict, default_color) -> list[Part]:
    """One :class:`Part` per Shape with at least one triangle.

    overrides : {mesh or Shape DEF name: (V, 3) local points}; unknown names raise KeyError,
                a wrong point count ValueError
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    known = set()
    textures: dict[str, np.ndarray | None] = {}
    parts = []
    for shape, m in scene.shapes():
        ifs = shape.geometry
        names = {n for n in (shape.name, ifs.name) if n}
        known |= names
        pts = _override(ifs, names, overrides)
        F = ifs.triangles()
        if len(F) == 0 or len(pts) == 0:
            continue
        V = pts @ m[:3, :3].T + m[:3, 3]
        app = shape.appearance
        color = app.diffuse_color if app is not None else default_color
        albedo = (np.clip(ifs.colors, 0.0, 1.0) if ifs.colors is not None and len(ifs.colors) == len(V)
                  else np.tile(np.clip(np.asarray(color, dtype=np.float64), 0, 1), (len(V), 1)))
        tex = None
        if app is not None and app.texture_url:
            url = app.texture_url
            if url not in textures:
                textures[url] = load_texture(base, url)
            tex = textures[url]
        corner_uv = None
        if tex is not None:
            corner_uv = tex_corners(ifs, F, pts)
            albedo = np.tile(np.asarray(color, dtype=np.float64), (len(V), 1))
        parts.append(Part(V, F, albedo, corner_uv, tex))
    unknown = set(overrides) - known
    if unknown:
        raise KeyError(f"overrides name no mesh in the scene: {', '.join(sorted(unknown))} "
                       f"(have: {', '.join(sorted(known))})")
    return parts


def _override(ifs: IndexedFaceSet, names: set, overrides: dict) -> np.ndarray:
    hit = [n for n in names if n in overrides]
    if not hit:
        return ifs.points
    pts = np.asarray(overrides[hit[0]], dtype=np.float64)
    if pts.shape != ifs.points.shape:
        raise ValueError(f"override for {hit[0]!r} has shape {pts.shape}, "
                         f"the mesh has {ifs.points.shape}")
    return pts


def tex_corners(ifs: IndexedFaceSet, F: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(T, 3, 2) texture coordinates per triangle corner."""
    tri_tex = ifs.tex_triangles()
    if tri_tex is not None and len(tri_tex) == len(F) and len(ifs.tex_points):
        if tri_tex.min() >= 0 and tri_tex.max() < len(ifs.tex_points):
            return ifs.tex_points[tri_tex]
        warnings.warn(f"mesh {ifs.name!r}: texCoordIndex out of range; using the default mapping",
                      RuntimeWarning, stacklevel=4)
    # VRML 97 default mapping: s along the box's longest side, t along the second longest
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    order = np.argsort(-(hi - lo), kind="stable")
    extent = max(float((hi - lo)[order[0]]), 1e-12)
    st = (pts[:, order[:2]] - lo[order[:2]]) / extent
    return st[F]


def load_texture(base: Path, url: str) -> np.ndarray | None:
    """The (h, w, 3) uint8 image at ``url`` (relative to ``base``), read-only and decoded once per
    file version, or None with a warning when unreadable."""
    path = Path(url)
    if not path.is_absolute():
        path = base / path
    try:
        st = path.stat()
        # a player draws the same images every frame: decode each file once (per version)
        return _read_texture(str(path), st.st_mtime_ns, st.st_size)
    except (OSError, ValueError) as e:
        warnings.warn(f"texture {path} could not be read ({type(e).__name__}); drawing the "
                      "material colour", RuntimeWarning, stacklevel=4)
        return None


@lru_cache(maxsize=16)
def _read_texture(path: str, mtime_ns: int, size: int) -> np.ndarray:
    import imageio.v3 as iio

    img = iio.imread(path)
    if img.dtype != np.uint8:
        img = np.clip(img.astype(np.float64) / (np.iinfo(img.dtype).max if np.issubdtype(
            img.dtype, np.integer) else 1.0) * 255.0, 0, 255).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] == 2:     # grey + alpha
        img = img[:, :, :1]
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    tex = texture_image(img)
    tex.flags.writeable = False                 # shared by every caller
    return tex


@dataclass
class Part:
    """One mesh to draw, in world coordinates.

    V (N, 3) float64, F (T, 3) int64, albedo (N, 3) float64 in [0, 1],
    corner_uv (T, 3, 2) float64 or None, texture (h, w, 3) uint8 or None
    """

    V: np.ndarray
    F: np.ndarray
    albedo: np.ndarray
    corner_uv: np.ndarray | None = None
    texture: np.ndarray | None = None


def texture_image(texture) -> np.ndarray:
    """A texture as contiguous (h, w, 3) uint8 (grey repeated, alpha dropped); ValueError otherwise."""
    t = np.asarray(texture)
    if t.ndim == 2:
        t = np.repeat(t[:, :, None], 3, axis=2)
    if t.ndim != 3 or t.shape[2] not in (3, 4) or t.dtype != np.uint8 or t.shape[0] * t.shape[1] == 0:
        raise ValueError(f"texture must be (h, w, 3) uint8, got {t.shape} {t.dtype}")
    return np.ascontiguousarray(t[:, :, :3])
