"""Moving every node of a head scene by one world-space deformation, consistently.

The truth of a synthetic subject is the generic head with new point positions and the same
topology.  Deformations are computed in world (model) coordinates, per mesh, as (V, 3)
arrays; :func:`apply_world_points` writes them back into each node's own frame, and moves
the centres of the Transforms that pivot a mesh (eyes) with it, so a later rotation of that
Transform turns the eye about its new centre.
"""

from __future__ import annotations

import numpy as np

from headmodel.scenegraph import Shape, Transform

__all__ = ["world_meshes", "apply_world_points", "nearest_displacement", "rigid_fit", "center_world"]


def world_meshes(scene) -> dict[str, np.ndarray]:
    """{mesh DEF name: (V, 3) float64 world points} for every IndexedFaceSet."""
    return {name: scene.world_points(name) for name in scene.meshes()}


def apply_world_points(scene, new_world: dict[str, np.ndarray], pivots: dict[str, np.ndarray] | None = None):
    """A copy of ``scene`` whose meshes sit at ``new_world`` {name: (V, 3) world points}.

    pivots : {Transform DEF name: (3,) new world position of its ``center``}; the Transform's
             center field is set to it (converted to the parent frame) before the child points
             are expressed in the new frame.  Meshes not named keep their points.
    """

    out = scene.copy()
    for tname, p in (pivots or {}).items():
        node = out.node(tname)
        if not isinstance(node, Transform):
            raise TypeError(f"{tname!r} is not a Transform")
        parent = out.world_matrix(tname) @ np.linalg.inv(node.matrix())
        node.center = _inv_apply(parent, np.asarray(p, dtype=np.float64)[None])[0]
    frames = {node.geometry.name: (node.geometry, m) for node, m, _ in out.walk()
              if isinstance(node, Shape) and node.geometry.name}      # one walk, not one per mesh
    for name, P in new_world.items():
        if name not in frames:
            raise KeyError(f"no mesh DEF {name!r} in the scene")
        ifs, m = frames[name]
        P = np.asarray(P, dtype=np.float64)
        if P.shape != ifs.points.shape:
            raise ValueError(f"{name}: {P.shape} points for a mesh of {ifs.points.shape}")
        ifs.points = _inv_apply(m, P)
    return out


def center_world(scene, name: str) -> np.ndarray:
    """(3,) world position of the ``center`` field of Transform ``name``."""
    node = scene.node(name)
    parent = scene.world_matrix(name) @ np.linalg.inv(node.matrix())
    return parent[:3, :3] @ node.center + parent[:3, 3]


def _inv_apply(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    A = np.linalg.inv(M)
    return P @ A[:3, :3].T + A[:3, 3]


def nearest_displacement(points: np.ndarray, skin: np.ndarray, skin_disp: np.ndarray, k: int = 8) -> np.ndarray:
    """Displacement (N, 3) of ``points`` (N, 3) taken from the k nearest skin points.

    skin (M, 3), skin_disp (M, 3); inverse-distance weights, so a point on the skin gets its
    own displacement and one beneath it a smooth blend.
    """
    from scipy.spatial import cKDTree

    k = min(k, len(skin))
    d, i = cKDTree(skin).query(points, k=k)
    d, i = d.reshape(len(points), k), i.reshape(len(points), k)
    w = 1.0 / np.maximum(d, 1e-6) ** 2
    w /= w.sum(axis=1, keepdims=True)
    return np.einsum("nk,nkj->nj", w, skin_disp[i])


def rigid_fit(P: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R (3, 3) and translation t (3,) minimising |R P + t - Q| (Kabsch), P, Q (N, 3)."""
    cp, cq = P.mean(axis=0), Q.mean(axis=0)
    U, _, Vt = np.linalg.svd((P - cp).T @ (Q - cq))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cq - R @ cp
