"""Pictures of the built generic head for docs/ (read back from the written files)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import json
from headmodel.feature_points import feature_point_positions, read_feature_points
from headmodel.formats import vrml97
from headmodel.render import add_title, annotate, contact_sheet, render_scene, save_png, scene_camera

__all__ = ["render_all", "visible"]

VIEWS = {"front": "front", "side": "side", "three_quarter": "three_quarter"}


def visible(scene, camera, points: np.ndarray, tol: float = 1.0) -> np.ndarray:
    """(K,) bool: which world points (K, 3) the camera sees (no surface in front of them)."""
    from .neutral import RayScene

    meshes = {}
    for shape, m in scene.shapes():
        g = shape.geometry
        meshes[g.name] = (g.points @ m[:3, :3].T + m[:3, 3], g.triangles())
    rays = RayScene(meshes)
    eye = -camera.R.T @ camera.t
    d = points - eye
    dist = np.linalg.norm(d, axis=1)
    _, t, _, _ = rays.first_hit(np.tile(eye, (len(points), 1)), d / dist[:, None])
    return t >= dist - tol


def _labelled(scene, view, size, base_dir, pos):
    cam = scene_camera(scene, view, (size, size))
    img = render_scene(scene, cam, base_dir=base_dir)
    labels = sorted(pos, key=lambda k: tuple(int(x) for x in k.split(".")))
    P = np.array([pos[k] for k in labels])
    uv, _ = cam.project(P)
    vis = visible(scene, cam, P)
    img = annotate(img, uv[~vis], [labels[i] for i in np.flatnonzero(~vis)], color="#8a8a8a", fontsize=6)
    return annotate(img, uv[vis], [labels[i] for i in np.flatnonzero(vis)], color="#d0102a", fontsize=7)


def render_all(data_dir: Path, docs_dir: Path, size: int = 900) -> list[Path]:
    """Write generic_head_{front,side,three_quarter,feature_points}.png into ``docs_dir``."""

    data_dir, docs_dir = Path(data_dir), Path(docs_dir)
    docs_dir.mkdir(parents=True, exist_ok=True)
    scene = vrml97.read(data_dir / "generic_head.wrl")
    out = []
    for name, view in VIEWS.items():
        path = docs_dir / f"generic_head_{name}.png"
        save_png(path, render_scene(scene, view, size=(size, size), base_dir=data_dir))
        out.append(path)
    fp = read_feature_points(data_dir / "feature_points.json")
    pos = feature_point_positions(scene, fp)
    fixed = json.loads((data_dir / "feature_points.json").read_text()).get("positions", {})
    pos.update({k: np.asarray(v, dtype=float) for k, v in fixed.items()})
    big = int(size * 1.6)
    sheet = contact_sheet([_labelled(scene, "front", big, data_dir, pos),
                           _labelled(scene, "side", big, data_dir, pos)])
    sheet = add_title(sheet, "MPEG-4 feature points of the generic head (red: visible, grey: hidden)")
    path = docs_dir / "generic_head_feature_points.png"
    save_png(path, sheet)
    out.append(path)
    for f in out:
        f.chmod(0o644)
    return out
