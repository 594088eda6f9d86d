"""Parts that are not fitted (eyes, teeth, tongue, hair) follow the fitted skin.

Only the connected skin mesh is fitted to the scan.  The rest moves with it:
- soft parts (teeth, tongue, hair) by the skin's displacement field, interpolated at each
  point from its nearest skin vertices (inverse-distance weights);
- eyeballs rigidly, by a translation and a uniform scale taken from their socket rim (the
  skin vertices around the eye), so they stay round and centred in the socket;
- Transform centres (eye pivots, jaw, head) by the same field, so rotations still pivot
  about the right place.
"""

from __future__ import annotations

import numpy as np

from headmodel.scenegraph import Shape, Transform

__all__ = ["displacement_field", "socket_similarity", "carry_scene"]


def displacement_field(skin_before: np.ndarray, skin_after: np.ndarray, query: np.ndarray,
                       k: int = 12, tree=None) -> np.ndarray:
    """(q, 3) displacement at query points (q, 3) from skin vertices before/after (n, 3).

    Inverse-square-distance blend of the k nearest skin vertices' displacements: smooth,
    and exact at the skin itself.
    """
    from scipy.spatial import cKDTree

    tree = tree or cKDTree(skin_before)
    k = min(k, len(skin_before))
    d, j = tree.query(np.asarray(query, dtype=np.float64), k=k)
    d = d.reshape(len(query), k)
    j = j.reshape(len(query), k)
    w = 1.0 / np.maximum(d, 1e-6) ** 2
    w /= w.sum(axis=1, keepdims=True)
    disp = skin_after - skin_before
    return np.einsum("qk,qkj->qj", w, disp[j])


def socket_similarity(centre: np.ndarray, radius: float, skin_before: np.ndarray,
                      skin_after: np.ndarray, *, rim_factor: float = 1.8,
                      scale_limits=(0.85, 1.15)) -> tuple[float, np.ndarray, np.ndarray]:
    """Translation and uniform scale of an eye socket: (scale, rim centre before (3,),
    rim centre after (3,)); a point p moves to after + scale * (p - before).

    centre (3,), radius: the eyeball; the rim is the skin within rim_factor * radius of it.
    """
    r = np.linalg.norm(skin_before - centre, axis=1)
    rim = r < rim_factor * radius
    if rim.sum() < 6:
        rim = r <= np.sort(r)[min(11, len(r) - 1)]
    a, b = skin_before[rim], skin_after[rim]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    s = np.sqrt(((b - cb) ** 2).sum() / max(((a - ca) ** 2).sum(), 1e-12))
    return float(np.clip(s, *scale_limits)), ca, cb


def _is_eyeball(name: str) -> bool:
    n = name.lower()
    return "eye" in n and "lash" not in n and "brow" not in n and "lid" not in n


def carry_scene(scene, skin: str, skin_before_world: np.ndarray, skin_after_world: np.ndarray):
    """Move every mesh but ``skin`` and every Transform centre of ``scene`` in place.

    skin_before_world, skin_after_world : (n, 3) the skin's world points before and after
    the fit (the skin mesh itself is set by the caller).  Returns {mesh name: "rigid" | "field"}.
    """
    from scipy.spatial import cKDTree

    tree = cKDTree(skin_before_world)
    how = {}
    pivots = {}
    for name, ifs in scene.meshes().items():
        if name == skin:
            continue
        M = scene.world_matrix(name)
        W = ifs.points @ M[:3, :3].T + M[:3, 3]
        if _is_eyeball(name):
            c = W.mean(axis=0)
            rad = float(np.linalg.norm(W - c, axis=1).max())
            s, ca, cb = socket_similarity(c, rad, skin_before_world, skin_after_world)
            W2 = cb + s * (W - ca)
            pivots[name] = (s, ca, cb, 1.5 * rad, c)
            how[name] = "rigid"
        else:
            W2 = W + displacement_field(skin_before_world, skin_after_world, W, tree=tree)
            how[name] = "field"
        Mi = np.linalg.inv(M)
        ifs.points = W2 @ Mi[:3, :3].T + Mi[:3, 3]
    _move_centres(scene, skin_before_world, skin_after_world, tree, pivots)
    return how


def _move_centres(scene, before, after, tree, pivots) -> None:
    """Transform centres follow the field; a centre inside an eyeball it holds (the eye's
    rotation pivots, however deeply nested) follows that eyeball's socket motion."""

    owner = {}  # Transform -> eyeball mesh in its subtree
    for node, _, anc in scene.walk():
        if isinstance(node, Shape) and node.geometry.name in pivots:
            for a in anc:
                if isinstance(a, Transform):
                    owner.setdefault(id(a), []).append(node.geometry.name)
    for node, m, _ in list(scene.walk()):
        if not isinstance(node, Transform):
            continue
        parent = m @ np.linalg.inv(node.matrix())
        pivot = parent[:3, :3] @ (node.translation + node.center) + parent[:3, 3]
        eyes = owner.get(id(node), [])
        if len(eyes) == 1 and np.linalg.norm(pivot - pivots[eyes[0]][4]) < pivots[eyes[0]][3]:
            s, ca, cb, _, _ = pivots[eyes[0]]
            new = cb + s * (pivot - ca)
        else:
            new = pivot + displacement_field(before, after, pivot[None], tree=tree)[0]
        local = np.linalg.solve(parent[:3, :3], new - parent[:3, 3])
        node.center = local - node.translation
