"""Random identities: the generic head deformed into a new, plausible person.

Three layers, applied in this order to every node of the generic head:

1. **MakeHuman identity targets** of the ten head regions (:data:`IDENTITY_REGIONS`): a random
   subset of the sliders (a ``-decr``/``-incr`` style pair is one signed slider), weights
   uniform in ±``max_weight``; left and right sliders of one feature share a weight up to a
   small asymmetry.  A node vertex moves with the target offset of its MakeHuman vertex
   (``makehuman_index``); vertices without one (proxy eyes, added parts) take the
   displacement of the nearest skin.
2. **A smooth random low-frequency deformation**: a few Gaussian bumps (1-3 mm, sigma
   15-35 mm) centred on the face and sides, each pushing along its centre's normal; a field
   over space, so everything near the skin follows it smoothly.
3. **A global size**: head height scaled by up to ±8 %, width and depth by the same factor
   with a small independent deviation, about the point between the eyes.

Eyeballs stay rigid spheres: each moves by the mean displacement of its own vertices,
i.e. it is re-centred in its deformed socket, and the eye Transform's centre moves along.
All randomness comes from the generator given, in a fixed order: same seed, same person.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headmodel.makehuman.deform import apply_world_points, center_world, nearest_displacement, world_meshes
from headmodel.makehuman.assets import (IDENTITY_REGIONS, N_BASE, base_vertices, identity_sliders, joint_cubes,
                                      read_target)
from headmodel.geometry import vertex_normals
from headmodel.scenegraph import Transform

__all__ = ["IdentitySettings", "make_identity", "identity_field", "IDENTITY_REGIONS", "JOINTS"]

JOINTS = ("mouth", "jaw", "head", "neck", "l-eye", "r-eye")


@dataclass(frozen=True)
class IdentitySettings:
    slider_chance: float = 0.35
    """Chance that one slider (or one left/right pair) is used."""
    max_weight: float = 0.7
    asymmetry: float = 0.08
    """Standard deviation of the left/right weight difference."""
    size_range: float = 0.08
    """Head height scale drawn uniformly in 1 ± this."""
    aspect_sd: float = 0.025
    n_bumps: tuple[int, int] = (4, 8)
    bump_sigma_mm: tuple[float, float] = (15.0, 35.0)
    bump_mm: tuple[float, float] = (1.0, 3.0)


def _draw_weights(rng: np.random.Generator, root: str, s: IdentitySettings) -> dict[str, float]:
    sliders = identity_sliders(root)
    by_feature: dict[str, list] = {}
    for sl in sliders:
        key = sl.name[2:] if sl.name[:2] in ("l-", "r-") else sl.name
        by_feature.setdefault(key, []).append(sl)
    weights = {}
    for key in sorted(by_feature):
        u, w = rng.random(), rng.uniform(-s.max_weight, s.max_weight)
        dev = rng.normal(0.0, s.asymmetry, 2)
        if u >= s.slider_chance:
            continue
        for sl in by_feature[key]:
            wk = w + {"l-": dev[0], "r-": dev[1]}.get(sl.name[:2], 0.0)
            weights[sl.name] = float(np.clip(wk if sl.neg else abs(wk) * 0.7, -1.0, 1.0))
    return weights


def target_offsets(root: str, weights: dict[str, float]) -> np.ndarray:
    """(N_BASE, 3) float64 summed offsets (decimetres) of the weighted sliders."""
    by_name = {sl.name: sl for sl in identity_sliders(root)}
    D = np.zeros((N_BASE, 3))
    for name in sorted(weights):
        w, sl = weights[name], by_name[name]
        path = sl.pos if w >= 0 or sl.neg is None else sl.neg
        idx, off = read_target(path)
        np.add.at(D, idx, abs(w) * off)
    return D


def identity_field(rng: np.random.Generator, generic, s: IdentitySettings, face_world: np.ndarray,
                   face_normals: np.ndarray) -> dict:
    """The bumps and size of layer 2 and 3, drawn (JSON-ready lists)."""
    front = np.flatnonzero(face_normals @ np.array([0.0, 0.0, 1.0]) > -0.3)
    n = int(rng.integers(s.n_bumps[0], s.n_bumps[1] + 1))
    centre_idx = rng.choice(front, size=n, replace=False)
    bumps = [{"center": face_world[i].tolist(), "direction": face_normals[i].tolist(),
              "sigma_mm": float(rng.uniform(*s.bump_sigma_mm)),
              "amplitude_mm": float(rng.uniform(*s.bump_mm) * rng.choice([-1.0, 1.0]))} for i in centre_idx]
    size = float(rng.uniform(1 - s.size_range, 1 + s.size_range))
    scale = [size * float(1 + rng.normal(0, s.aspect_sd)), size, size * float(1 + rng.normal(0, s.aspect_sd))]
    return {"bumps": bumps, "scale": scale}


def _bump_disp(P: np.ndarray, bumps: list[dict]) -> np.ndarray:
    """(N, 3) displacement of the Gaussian bumps at points P (N, 3)."""
    out = np.zeros_like(P)
    for b in bumps:
        r2 = ((P - np.asarray(b["center"])) ** 2).sum(axis=1)
        out += (b["amplitude_mm"] * np.exp(-r2 / (2 * b["sigma_mm"] ** 2)))[:, None] * np.asarray(b["direction"])
    return out


def _eye_centre(eye: str, P: np.ndarray, pivots: dict, generic) -> list:
    """The eyeball's rotation centre: its eye Transform's centre, else the vertex mean."""
    names = generic.eye_pivots.get(eye, ())
    return (np.asarray(pivots[names[0]]) if names else P.mean(axis=0)).tolist()


def make_identity(rng: np.random.Generator, generic, settings: IdentitySettings | None = None):
    """A new person from the generic head.

    generic : headmodel.makehuman.generic.Generic (scene, makehuman_index, makehuman_to_model, ...)
    returns (scene_truth, info): the deformed Scene (generic topology, node names, vertex
    order) and a JSON-ready dict: slider weights, bumps, scale, origin (3,), joints
    {name: (3,) mm} moved like the head, eye_centers {mesh: (3,)}.
    """

    s = settings or IdentitySettings()
    root = str(generic.makehuman_root)
    weights = _draw_weights(rng, root, s)
    L = generic.makehuman_to_model[:3, :3]
    D = target_offsets(root, weights) @ L.T                         # mm, model axes
    W = world_meshes(generic.scene)
    face = generic.face
    face_idx = generic.makehuman_index[face]
    d_face = np.where((face_idx >= 0)[:, None], D[np.maximum(face_idx, 0)], 0.0)
    fw = W[face]
    fn = vertex_normals(fw, generic.scene.node(face).triangles())
    field = identity_field(rng, generic, s, fw, fn)
    eyes = generic.eye_meshes
    origin = np.mean([W[e].mean(axis=0) for e in eyes], axis=0) if eyes else fw.mean(axis=0)
    scale = np.asarray(field["scale"])

    def move(P: np.ndarray, d_targets: np.ndarray) -> np.ndarray:
        Q = P + d_targets
        Q = Q + _bump_disp(P, field["bumps"])
        return origin + (Q - origin) * scale

    new, pivots = {}, {}
    for name, P in W.items():
        idx = generic.makehuman_index.get(name)
        d = np.zeros_like(P)
        has = np.zeros(len(P), bool) if idx is None else idx >= 0
        d[has] = D[idx[has]]
        if (~has).any():
            d[~has] = nearest_displacement(P[~has], fw, d_face)
        if name in eyes:
            c = P.mean(axis=0)
            c_new = move(c[None], d.mean(axis=0)[None])[0]
            new[name] = P - c + c_new          # rigid: the eyeball keeps its shape
            for t in generic.eye_pivots.get(name, ()):
                pivots[t] = center_world(generic.scene, t) + (c_new - c)
        else:
            new[name] = move(P, d)
    cubes = joint_cubes(root)
    B = base_vertices(root)
    M = generic.makehuman_to_model
    joints, joints0 = {}, {}
    for j in JOINTS:
        if j in cubes:
            joints0[j] = M[:3, :3] @ B[cubes[j]].mean(axis=0) + M[:3, 3]
            joints[j] = move(joints0[j][None], D[cubes[j]].mean(axis=0)[None])[0]
    # other pivots (jaw hinge, neck): their joint when they sit on one, else the nearest skin's motion
    for node, _, _ in generic.scene.walk():
        if isinstance(node, Transform) and node.name and node.name not in pivots and np.any(node.center):
            c = center_world(generic.scene, node.name)
            near = [j for j, p in joints0.items() if np.linalg.norm(p - c) < 2.0]
            pivots[node.name] = (c + joints[near[0]] - joints0[near[0]] if near else
                                 move(c[None], nearest_displacement(c[None], fw, d_face))[0])
    truth = apply_world_points(generic.scene, new, pivots)
    joints = {k: v.tolist() for k, v in joints.items()}
    info = {"sliders": weights, "bumps": field["bumps"], "scale": field["scale"], "origin": origin.tolist(),
            "joints": joints, "eye_centers": {e: _eye_centre(e, new[e], pivots, generic) for e in eyes},
            "regions": list(IDENTITY_REGIONS)}
    return truth, info
