"""The two eyeballs of the generic head, in model coordinates, looking straight along +z.

From the high-poly eye proxy we keep each eye's textured eyeball and drop its cornea
shell: the shell is mapped to a transparent corner of brown_eye.png, and an opaque
renderer would draw it as a white cap hiding the iris.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.scenegraph import triangulate

from .eyes import (IRIS_UV, IRIS_UV_RADIUS, fit_proxy, gaze_rotation, read_mhclo,
                   read_proxy_obj, split_eyes, uv_to_surface)
from .topology import vertex_components

__all__ = ["Eyeball", "build_eyeballs"]


@dataclass
class Eyeball:
    """points (n, 3) mm; faces (f, 4); uvs (m, 2); tex_faces (f, 4); centre, pupil (3,);
    iris_radius mm (3D, about the gaze axis); pupil_tri / pupil_bary locate the pupil
    on triangulate(faces)."""

    points: np.ndarray
    faces: np.ndarray
    uvs: np.ndarray
    tex_faces: np.ndarray
    centre: np.ndarray
    pupil: np.ndarray
    iris_radius: float
    pupil_tri: int
    pupil_bary: np.ndarray


def _tris(faces):
    return triangulate(np.full(len(faces), faces.shape[1]), faces.reshape(-1))


def _one_eye(P, f, uv, tf, verts, centre, side) -> Eyeball:
    keep = np.all(np.isin(f, verts), axis=1)
    local = np.full(len(P), -1)
    local[verts] = np.arange(len(verts))
    faces, tfaces = local[f[keep]], tf[keep]
    tused, tlocal = np.unique(tfaces, return_inverse=True)
    uvs, tfaces = uv[tused], tlocal.reshape(tfaces.shape)
    pts = P[verts]
    T, TT = _tris(faces), _tris(tfaces)
    pupil = uv_to_surface(pts, T, uvs, TT, np.array([IRIS_UV[side]]))[0][0]
    R = gaze_rotation(centre, pupil)
    pts = (pts - centre) @ R.T + centre
    pos, tid, bary = uv_to_surface(pts, T, uvs, TT, np.array([IRIS_UV[side]]))
    ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    ring = np.c_[np.cos(ang), np.sin(ang)] * IRIS_UV_RADIUS + IRIS_UV[side]
    rim = uv_to_surface(pts, T, uvs, TT, ring)[0]
    iris_r = float(np.linalg.norm(rim[:, :2] - pos[0, :2], axis=1).mean())
    return Eyeball(pts, faces, uvs, tfaces, centre.copy(), pos[0], iris_r, int(tid[0]), bary[0])


def build_eyeballs(eye_dir: Path, base_vertices_mm: np.ndarray, centres: dict[str, np.ndarray]) -> dict[str, Eyeball]:
    """{"left", "right"} eyeballs from ``eye_dir``/<name>.mhclo placed on the base mesh.

    base_vertices_mm (N, 3): base.obj vertices already in model millimetres (the .mhclo
    offsets scale with the reference distances, so the unit carries through).
    centres: eyeball rotation centres (3,) per side, model mm.
    """
    eye_dir = Path(eye_dir)
    proxy = read_mhclo(eye_dir / f"{eye_dir.name}.mhclo")
    P = fit_proxy(proxy, base_vertices_mm)
    _, uv, f, tf = read_proxy_obj(eye_dir / proxy.obj_file)
    lab = vertex_components(len(P), f)
    out = {}
    for side, comp in split_eyes(P, f).items():
        # each side holds a textured eyeball and a cornea shell; the eyeball is the
        # piece whose uvs cover the iris of its side
        pieces = [np.intersect1d(comp, np.flatnonzero(lab == k)) for k in np.unique(lab[comp])]
        def covers(vs):
            fs = np.all(np.isin(f, vs), axis=1)
            t = uv[np.unique(tf[fs])]
            c = np.asarray(IRIS_UV[side])
            return bool(np.all(t.min(0) < c) and np.all(t.max(0) > c))
        eyeball = [p for p in pieces if covers(p)]
        if len(eyeball) != 1:
            raise ValueError(f"{eye_dir}: cannot tell the {side} eyeball from its cornea")
        out[side] = _one_eye(P, f, uv, tf, eyeball[0], np.asarray(centres[side], float), side)
    return out
