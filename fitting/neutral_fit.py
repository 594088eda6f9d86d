"""What a neutral fit gives and the scene handling both fits share (fitting.scan and fitting.photo):
the result, the deformable copy of the generic skin, moving the other nodes with it, the FAPU
the fitted head measures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel.feature_points import scene_fapu
from fitting.rigid import invert, transform_points

__all__ = ["FitResult", "working_skin", "move_all_but", "fapu_metrics"]



@dataclass
class FitResult:
    """scene: fitted Scene (generic node names and vertex order); scan_to_model (4, 4): scan
    points in the declared unit -> model mm; metrics: JSON-ready, units in key names;
    residual_mm (V_skin,) per skin vertex (NaN without data); vertex_colors (V_skin, 3) or
    None: the scan's colour at each skin vertex, for the texture bake."""

    scene: object
    scan_to_model: np.ndarray
    metrics: dict = field(default_factory=dict)
    residual_mm: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None


def working_skin(scene_generic, skin: str = "Face"):
    """A deformable copy of the generic head and its skin: (scene, skin IndexedFaceSet,
    skin world matrix (4, 4), skin world points V0 (V, 3), skin triangles F (T, 3))."""

    scene = scene_generic.copy()
    ifs = scene.node(skin)
    Mskin = scene.world_matrix(skin)
    return scene, ifs, Mskin, transform_points(Mskin, ifs.points), ifs.triangles()


def move_all_but(scene, skip: str | None, M: np.ndarray) -> None:
    """Apply the world transform M (4, 4) to every mesh but ``skip`` and every Transform centre."""

    for name, mesh in scene.meshes().items():
        if name != skip:
            Mw = scene.world_matrix(name)
            mesh.points = transform_points(invert(Mw) @ M @ Mw, mesh.points)
    for node, _, _ in list(scene.walk()):
        if hasattr(node, "center") and node.name:
            _scale_pivot(scene, node, M)


def fapu_metrics(scene, fps) -> dict:
    """{'fapu_mm': the FAPU the scene's feature points measure}, or {} when they do not resolve."""
    try:
        return {"fapu_mm": scene_fapu(scene, fps)}
    except (KeyError, TypeError, ValueError):
        return {}


def _scale_pivot(scene, node, M) -> None:
    """Move a Transform's centre by the world transform M (4, 4) (its children stay put)."""
    world = scene.world_matrix(node.name) @ np.linalg.inv(node.matrix())
    pivot = world[:3, :3] @ (node.translation + node.center) + world[:3, 3]
    new = M[:3, :3] @ pivot + M[:3, 3]
    node.center = np.linalg.solve(world[:3, :3], new - world[:3, 3]) - node.translation
