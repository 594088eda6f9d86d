"""Cast shadows of the synthetic photos' key light: how much of the light reaches each
visible surface point.

:mod:`synth.shading` lights a point by its normal alone, so a side light leaves the far
side of the nose, the eye sockets under the brow and the neck under the jaw as bright as
their normals say.  Here a ray is cast from each point that faces the light towards it
through every mesh of the photo (head, hair, shirt, board) with open3d's
``RaycastingScene.test_occlusions``; a light of some angular size (a window, a softbox) is
sampled by a few directions spread over its disc, so a shadow's edge fades over a
penumbra instead of a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Shadows", "key_light_visibility", "light_disc_directions"]

# rays start this far off the surface (mm, along the normal facing the camera), so that a
# ray does not hit the triangle it starts on or its flat neighbours (the head's triangles
# are 1-5 mm; a smaller offset leaves speckle on the cheeks at grazing light)
_OFFSET_MM = 0.3
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Shadows:
    """What casts the key light's shadows in a photo and how soft they are.

    meshes    : [(V (N, 3) float world mm, F (T, 3) int)] every surface that can cast one
    radius_deg: the key light's angular radius (0: a point light, hard edges; a 60 cm
                softbox at 1.5 m is about 11 deg)
    rays      : directions sampled over the light's disc when radius_deg > 0
    """

    meshes: tuple
    radius_deg: float = 0.0
    rays: int = 8


def light_disc_directions(direction, *, radius_deg: float, rays: int) -> np.ndarray:
    """(rays, 3) unit directions spread evenly over a disc of angular radius ``radius_deg``
    about ``direction`` (3,) (a sunflower pattern: equal area per ray); one ray, the
    direction itself, for a point light (radius 0 or rays 1)."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    if radius_deg <= 0 or rays <= 1:
        return d[None]
    a = np.cross(d, [0.0, 1.0, 0.0] if abs(d[1]) < 0.9 else [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(d, a)
    k = np.arange(rays)
    r = np.tan(np.radians(radius_deg)) * np.sqrt((k + 0.5) / rays)
    phi = 2 * np.pi * _GOLDEN * k
    out = d[None] + r[:, None] * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def key_light_visibility(meshes, P: np.ndarray, n: np.ndarray, direction, *, radius_deg: float = 0.0,
                         rays: int = 8, pixel: np.ndarray | None = None) -> np.ndarray:
    """(M,) float64 share in [0, 1] of the key light that reaches each point, not blocked by
    any mesh.

    meshes    : [(V (N, 3) float world mm, F (T, 3) int)] everything that can cast a shadow
    P, n      : (M, 3) visible surface points (world mm) and their unit normals, turned
                towards the camera
    direction : (3,) from the scene towards the key light
    radius_deg: the light's angular radius (0: a point light, hard shadows)
    rays      : directions sampled over the light's disc when radius_deg > 0
    pixel     : (M,) int flat pixel index; turns the disc's pattern per pixel (a fixed
                golden-ratio step, no random draw), so the penumbra's steps become fine grain
                that the lens blur smooths, not bands
    Points whose normal faces away from the centre of the light are returned as 1: the
    Lambert term already leaves them dark.
    """
    import open3d as o3d

    M = len(P)
    vis = np.ones(M)
    dirs = light_disc_directions(direction, radius_deg=radius_deg, rays=rays)
    todo = np.flatnonzero(n @ dirs.mean(axis=0) > -np.sin(np.radians(radius_deg)))
    if not len(todo) or not meshes:
        return vis
    scene = o3d.t.geometry.RaycastingScene()
    for V, F in meshes:
        if len(F):
            scene.add_triangles(o3d.core.Tensor(np.asarray(V, np.float32)),
                                o3d.core.Tensor(np.asarray(F, np.uint32)))
    start = P[todo] + _OFFSET_MM * n[todo]
    lit = np.zeros(len(todo))
    spin = None
    if len(dirs) > 1 and pixel is not None:
        spin = 2 * np.pi * ((np.asarray(pixel)[todo] * _GOLDEN) % 1.0)
    d0 = dirs.mean(axis=0)
    d0 /= np.linalg.norm(d0)
    for d in dirs:
        dd = np.broadcast_to(d, start.shape)
        if spin is not None:
            dd = _rotated_about(dd, d0, spin)
        ok = np.einsum("ij,ij->i", n[todo], dd) > 0       # a ray into the surface is no light
        ray = np.hstack([start, dd]).astype(np.float32)
        hit = scene.test_occlusions(o3d.core.Tensor(ray)).numpy().astype(bool)
        lit += ok & ~hit
    vis[todo] = lit / len(dirs)
    return vis


def _rotated_about(d: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(M, 3) the unit vectors d (M, 3) turned by angle (M,) rad about the unit axis (3,)
    (Rodrigues)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return d * c + np.cross(axis, d) * s + axis[None] * (d @ axis)[:, None] * (1 - c)
