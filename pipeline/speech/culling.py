"""Drawing less: the polygons a fixed camera can never see while the model talks.

A talking head seen from a fixed camera shows its front: the back of the head, the hair
behind it and the far sides of the ears face away from the camera in every frame, yet a
z-buffer renderer rasterizes them every frame, only to hide them.  A polygon is left out
when it faces away from the camera by more than the head can turn (``sin(max_head_rad)``
plus a margin), no table of the ADT moves any of its vertices, and no animated Transform
(other than the head's own rotations, which the margin covers) carries its mesh.  The
points stay (the ADT indexes them); only faces go.  Windings are taken as VRML's
counter-clockwise; a model drawn otherwise is caught by :func:`culled_scene`'s check, which
renders the neutral face both ways and keeps the full scene unless they agree.
"""

from __future__ import annotations

import numpy as np

from headmodel.faps import fap_number
from headmodel.render import render_scene
from headmodel.scenegraph import IndexedFaceSet, Shape

__all__ = ["culled_scene", "cull_polygons", "MARGIN"]

MARGIN = 0.15
_HEAD_FAPS = {fap_number(n) for n in ("head_pitch", "head_yaw", "head_roll")}
# share of pixels allowed to differ between the full and the culled neutral picture
_AGREE = 1e-4


def cull_polygons(ifs: IndexedFaceSet, world: np.ndarray, eye: np.ndarray, moved: np.ndarray,
                  threshold: float) -> np.ndarray:
    """(P,) bool: polygons of ``ifs`` to leave out.  world (4, 4) its frame; eye (3,) the
    camera centre; moved (V,) bool vertices some table moves; threshold: cos of the angle
    beyond which a polygon faces away."""
    sizes, idx = ifs.face_sizes, ifs.face_index
    if len(sizes) == 0:
        return np.zeros(0, dtype=bool)
    P = ifs.points @ world[:3, :3].T + world[:3, 3]
    starts = np.cumsum(sizes) - sizes
    a, b, c = P[idx[starts]], P[idx[starts + 1]], P[idx[starts + 2]]
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    d = a - eye
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    still = np.add.reduceat(moved[idx].astype(np.int64), starts) == 0
    return (np.einsum("ij,ij->i", n, d) > threshold) & still


def culled_scene(scene, adt, camera, *, max_head_rad: float, base_dir=None):
    """(scene to draw, share of polygons left out): a copy of ``scene`` without the polygons
    the camera cannot see while the head turns at most ``max_head_rad``; the scene itself
    (and 0.0) when leaving them out would change the neutral picture."""
    threshold = float(np.sin(min(abs(max_head_rad), 1.2))) + MARGIN
    moved: dict[str, set] = {}
    carried = set()
    for table in adt.tables:
        for m in table.meshes:
            moved.setdefault(m.node, set()).update(int(v) for v in m.vertices)
        if table.fap not in _HEAD_FAPS:
            carried.update(t.node for t in table.transforms)
    eye = -camera.R.T @ camera.t
    out = scene.copy()
    total, dropped = 0, 0
    for node, world, anc in out.walk():
        if not isinstance(node, Shape) or not isinstance(node.geometry, IndexedFaceSet):
            continue
        ifs = node.geometry
        total += len(ifs.face_sizes)
        if any(getattr(a, "name", None) in carried for a in anc) or len(ifs.face_sizes) == 0:
            continue
        mask = np.zeros(len(ifs.points), dtype=bool)
        mask[list(moved.get(ifs.name, ()))] = True
        cull = cull_polygons(ifs, world, eye, mask, threshold)
        if cull.any():
            _drop(ifs, cull)
            dropped += int(cull.sum())
    if dropped == 0:
        return scene, 0.0
    full = render_scene(scene, camera, backend="numpy", base_dir=base_dir)
    less = render_scene(out, camera, backend="numpy", base_dir=base_dir)
    if (np.abs(full.astype(np.int16) - less).max(axis=2) > 8).mean() > _AGREE:
        return scene, 0.0
    return out, dropped / max(total, 1)


def _drop(ifs: IndexedFaceSet, cull: np.ndarray) -> None:
    keep = ~cull
    per_corner = np.repeat(keep, ifs.face_sizes)
    ifs.face_index = ifs.face_index[per_corner]
    if ifs.tex_index is not None:
        ifs.tex_index = ifs.tex_index[per_corner]
    ifs.face_sizes = ifs.face_sizes[keep]
