"""Headless pictures of head models: shaded, textured or heat-mapped, from named views.

Two backends draw the same :class:`~headmodel.camera.Camera` exactly:

- ``'numpy'``: the z-buffer of :mod:`headmodel.raster` (its loops compiled with numba, the
  same bytes as its pure-numpy reference); deterministic, needs no system library.
- ``'open3d'``: open3d's legacy ``Visualizer`` on an EGL offscreen context
  (:mod:`headmodel._render_o3d`); it reproduces cameras with square pixels and a centred
  principal point (all presets and ``Camera.look_at``), others go to numpy
  (:func:`open3d_can_draw`).

``backend='auto'`` is numpy: since its loops are compiled it draws a head 2-3x faster than
open3d on Mesa's software EGL (``make bench``, bench_render), and the same pictures on every
machine, with or without EGL.  Shading is two-sided per-pixel Lambert with a key light
above-left of the camera, a weak fill from the camera and a little specular.

Annotation helpers (:func:`annotate`, :func:`add_title`, :func:`add_colorbar`,
:func:`contact_sheet`) live in :mod:`headmodel._annotate` and are re-exported here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from headmodel._annotate import add_colorbar, add_title, annotate, contact_sheet, heat_colors
from headmodel.camera import PRESETS, Camera, camera_preset
from headmodel.scene_parts import Part, scene_parts, texture_image
from headmodel import _render_o3d, raster
from headmodel.atomic import atomic_path
from headmodel.geometry import vertex_normals

__all__ = ["Camera", "camera_preset", "PRESETS", "render_arrays", "render_scene", "heat_colors",
           "annotate", "add_title", "add_colorbar", "contact_sheet", "save_png", "BACKENDS",
           "resolve_backend", "open3d_can_draw", "scene_camera"]

BACKENDS = ("auto", "numpy", "open3d")
DEFAULT_COLOR = (0.8, 0.8, 0.8)


def resolve_backend(backend: str, camera: Camera | None = None) -> str:
    """'auto' | 'numpy' | 'open3d' -> the backend that will draw ('numpy' or 'open3d').

    'auto' gives 'numpy'.  An explicit 'open3d' without a working EGL context raises
    RuntimeError; open3d's view control keeps only the vertical focal length, so a
    ``camera`` with fx != fy, skew or an off-centre principal point is refused (ValueError).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r} (have: {', '.join(BACKENDS)})")
    if backend in ("auto", "numpy"):
        return "numpy"
    if camera is not None and not open3d_can_draw(camera):
        raise ValueError("open3d draws only cameras with fx == fy, no skew and the principal "
                         "point at the image centre; use backend='numpy'")

    if not _render_o3d.available():
        raise RuntimeError(f"open3d rendering is unavailable: {_render_o3d.probe_error()}")
    return "open3d"


def open3d_can_draw(camera: Camera) -> bool:
    """True when open3d's legacy view control reproduces ``camera`` exactly."""
    K, w, h = camera.K, camera.width, camera.height
    return bool(np.isclose(K[0, 0], K[1, 1], rtol=1e-9) and abs(K[0, 1]) < 1e-9
                and abs(K[0, 2] - (w - 1) / 2) < 1e-6 and abs(K[1, 2] - (h - 1) / 2) < 1e-6)


def render_arrays(V, F, camera: Camera, *, colors=None, uv=None, texture=None,
                  base_color=DEFAULT_COLOR, backend: str = "auto",
                  background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Picture of one triangle mesh.

    V          : (N, 3) float64 world points (mm)
    F          : (T, 3) int64 triangles
    camera     : the Camera (its size is the image size)
    colors     : (N, 3) float per-vertex colours in [0, 1] (heat maps), or None
    uv         : (N, 2) per-vertex or (T, 3, 2) per-corner texture coordinates, (0, 0) the
                 texture's bottom-left (VRML convention); needed with ``texture``
    texture    : (h, w, 3) uint8 image (row 0 at the top), or None; replaces the colours
    base_color : (3,) float colour where neither colours nor texture are given
    backend    : 'auto' | 'numpy' | 'open3d'
    background : (3,) float in [0, 1]
    returns    : (H, W, 3) uint8
    """
    V = _points(V, "V")
    F = _faces(F, len(V))
    albedo = _albedo(colors, base_color, len(V))
    corner_uv = tex = None
    if texture is not None:
        if uv is None:
            raise ValueError("a texture needs uv coordinates")
        tex = texture_image(texture)
        corner_uv = _corner_uv(uv, F, len(V))
    return _draw([Part(V, F, albedo, corner_uv, tex)], camera, background, backend)


def render_scene(scene, camera: Camera | str = "front", size=(512, 512), *,
                 backend: str = "auto", base_dir=None, overrides=None,
                 background=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Picture of every Shape of a :class:`~headmodel.scenegraph.Scene`.

    camera    : a Camera, or a preset name framing the scene's world bounding box
    size      : (width, height), used with a preset name
    base_dir  : folder ImageTexture urls are relative to (default: the working folder);
                a missing image draws the material colour and warns
    overrides : {mesh or Shape DEF name: (V, 3) points in that mesh's own coordinates}
                drawn instead of the stored points (deformed heads without a scene copy)
    returns   : (H, W, 3) uint8
    """

    parts = scene_parts(scene, base_dir, overrides or {}, DEFAULT_COLOR)
    if isinstance(camera, str):
        camera = scene_camera(parts, camera, size)
    return _draw(parts, camera, background, backend)


def scene_camera(parts_or_scene, view: str, size=(512, 512)) -> Camera:
    """The preset ``view`` framing a scene's (or a list of parts') world bounding box."""
    if isinstance(parts_or_scene, list):
        pts = [p.V for p in parts_or_scene if len(p.V)]
    else:
        pts = [m[:3, :3] @ s.geometry.points.T + m[:3, 3:] for s, m in parts_or_scene.shapes()]
        pts = [p.T for p in pts if p.size]
    if not pts:
        raise ValueError("the scene has no points to frame")
    allp = np.concatenate(pts)
    return camera_preset(view, allp.min(axis=0), allp.max(axis=0), size)


def _draw(parts: list[Part], camera: Camera, background, backend: str) -> np.ndarray:
    bg = np.asarray(background, dtype=np.float64).reshape(3)
    if resolve_backend(backend, camera) == "open3d":
        from headmodel import _render_o3d

        return _render_o3d.render(parts, camera, bg)
    return _draw_numpy(parts, camera, bg)


def _draw_numpy(parts: list[Part], camera: Camera, bg: np.ndarray) -> np.ndarray:
    offsets = np.cumsum([0] + [len(p.V) for p in parts])
    V = np.concatenate([p.V for p in parts]) if parts else np.zeros((0, 3))
    F = np.concatenate([p.F + o for p, o in zip(parts, offsets)]) if parts else np.zeros((0, 3), np.int64)
    albedo = np.concatenate([p.albedo for p in parts]) if parts else np.zeros((0, 3))
    normals = np.concatenate([vertex_normals(p.V, p.F) for p in parts]) if parts else V
    textures = [p.texture for p in parts if p.texture is not None]
    corner_uv = tex_id = None
    if textures:
        corner_uv = np.concatenate([p.corner_uv if p.texture is not None
                                    else np.zeros((len(p.F), 3, 2)) for p in parts])
        ids, k = [], 0
        for p in parts:
            ids.append(np.full(len(p.F), k if p.texture is not None else -1, dtype=np.int64))
            k += p.texture is not None
        tex_id = np.concatenate(ids)
    return raster.render(V, F, camera, albedo, corner_uv, tex_id, textures, bg, normals)


def save_png(path, image: np.ndarray) -> None:
    """Write ``image`` (H, W, 3) or (H, W, 4) uint8 as a PNG, atomically."""
    import imageio.v3 as iio

    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"image must be (H, W, 3|4) uint8, got {image.shape} {image.dtype}")
    # encoded in memory: a write that fails (a full disk) is then one OSError of ours, not
    # also an imageio plugin's second failure, printed as a traceback when it is collected
    data = iio.imwrite("<bytes>", image, extension=".png")
    with atomic_path(Path(path), suffix=".png") as tmp:
        tmp.write_bytes(data)


# -- validation ----------------------------------------------------------------------------
def _points(V, what: str) -> np.ndarray:
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3:
        raise ValueError(f"{what} must be (N, 3), got {V.shape}")
    if not np.isfinite(V).all():
        raise ValueError(f"{what} has non-finite coordinates")
    return V


def _faces(F, n: int) -> np.ndarray:
    F = np.asarray(F)
    if F.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
        raise ValueError(f"F must be (T, 3) integers, got {F.shape} {F.dtype}")
    if F.min() < 0 or F.max() >= n:
        raise ValueError(f"F indexes vertices outside 0..{n - 1}")
    return F.astype(np.int64)


def _albedo(colors, base_color, n: int) -> np.ndarray:
    if colors is None:
        c = np.asarray(base_color, dtype=np.float64).reshape(3)
        return np.tile(np.clip(c, 0.0, 1.0), (n, 1))
    c = np.asarray(colors, dtype=np.float64)
    if c.shape != (n, 3):
        raise ValueError(f"colors must be ({n}, 3), got {c.shape}")
    return np.clip(np.nan_to_num(c, nan=0.5), 0.0, 1.0)


def _corner_uv(uv, F: np.ndarray, n: int) -> np.ndarray:
    uv = np.asarray(uv, dtype=np.float64)
    if uv.shape == (n, 2):
        return uv[F]
    if uv.shape == (len(F), 3, 2):
        return uv
    raise ValueError(f"uv must be ({n}, 2) or ({len(F)}, 3, 2), got {uv.shape}")
