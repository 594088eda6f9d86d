"""Ground truth of a synthetic photo subject for the photo-fitting tests and bench.

Not part of the pipeline: reads SUBJECT/truth/ (cameras.json, grid.npz, neutral.wrl) and
gives, per view, the true pixel position and visibility of every grid node.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def load_truth(subject) -> dict:
    """{'cams': {view: Camera (model frame)}, 'board_to_world' (4, 4), 'board': dict,
    'scene': true Scene, 'nodes' (N,) int64, 'edges' (G, 2) int64}"""
    from headmodel.camera import Camera
    from headmodel.formats import vrml97

    root = Path(subject) / "truth"
    cj = json.loads((root / "cameras.json").read_text())
    cams = {v: Camera(c["K"], c["R"], c["t"], c["width"], c["height"]) for v, c in cj["cameras"].items()}
    with np.load(root / "grid.npz") as z:
        nodes, edges = z["nodes"].astype(np.int64), z["edges"].astype(np.int64)
    scene = vrml97.read(root / "neutral.wrl")
    return {"cams": cams, "board_to_world": np.array(cj["board_to_world"]), "board": cj["board"],
            "scene": scene, "nodes": nodes, "edges": edges}


def visible_nodes(truth: dict, view: str, min_cos: float = 0.25, tol_mm: float = 1.0):
    """True pixels (N, 2) of the grid nodes in ``view`` and visibility (N,) bool: facing the
    camera (cos > min_cos) and the first surface hit along the ray."""
    import open3d as o3d

    from headmodel.geometry import vertex_normals

    scene, cam = truth["scene"], truth["cams"][view]
    rs = o3d.t.geometry.RaycastingScene()
    for shape, m in scene.shapes():
        g = shape.geometry
        V = (g.points @ m[:3, :3].T + m[:3, 3]).astype(np.float32)
        rs.add_triangles(V, g.triangles().astype(np.uint32))
    W = scene.world_points("Face")
    F = scene.node("Face").triangles()
    N = vertex_normals(W, F)
    P = W[truth["nodes"]]
    uv, depth = cam.project(P)
    d = cam.center - P
    dist = np.linalg.norm(d, axis=1)
    d /= dist[:, None]
    facing = (N[truth["nodes"]] * d).sum(axis=1) > min_cos
    rays = np.concatenate([np.repeat(cam.center[None], len(P), 0), -d], axis=1).astype(np.float32)
    hit = rs.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    vis = facing & (np.abs(hit - dist) < tol_mm)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    return uv, vis & inside
