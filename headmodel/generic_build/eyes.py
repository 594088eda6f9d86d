"""Eyeballs from a MakeHuman eye proxy: the proxy .obj placed on the base mesh by its .mhclo.

A .mhclo ``verts`` line is either one base-mesh vertex index (the proxy vertex sits on it)
or ``v1 v2 v3 w1 w2 w3 d1 d2 d3``: the proxy vertex is w1*V[v1] + w2*V[v2] + w3*V[v3] plus
the offset d scaled per axis.  The axis scale comes from ``x_scale a b s`` (and y, z):
scale_x = |V[a].x - V[b].x| / s, so offsets follow the size of the body they were made on.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .topology import vertex_components
from headmodel.geometry import axis_angle_matrix

__all__ = ["Proxy", "read_mhclo", "read_proxy_obj", "fit_proxy", "split_eyes"]


@dataclass
class Proxy:
    """Parsed .mhclo: ref (n, 3) int64, weights (n, 3), offsets (n, 3), scale_refs (3, 3) [a, b, s]."""

    obj_file: str
    ref: np.ndarray
    weights: np.ndarray
    offsets: np.ndarray
    scale_refs: np.ndarray


def read_mhclo(path: str | Path) -> Proxy:
    """Parse the ``obj_file``, ``x/y/z_scale`` and ``verts`` sections of a .mhclo file."""
    path = Path(path)
    obj_file, scale = None, np.full((3, 3), np.nan)
    ref, w, d = [], [], []
    in_verts = False
    for line in path.read_text(encoding="utf-8").splitlines():
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        key = words[0]
        if key == "obj_file":
            obj_file = words[1]
        elif key in ("x_scale", "y_scale", "z_scale"):
            scale["xyz".index(key[0])] = [float(x) for x in words[1:4]]
        elif key == "verts":
            in_verts = True
        elif key in ("weights", "delete_verts"):
            in_verts = False
        elif in_verts and key[0].isdigit():
            if len(words) == 1:
                ref.append([int(words[0])] * 3), w.append([1.0, 0.0, 0.0]), d.append([0.0] * 3)
            else:
                ref.append([int(x) for x in words[:3]])
                w.append([float(x) for x in words[3:6]])
                d.append([float(x) for x in words[6:9]] if len(words) >= 9 else [0.0] * 3)
    if obj_file is None or np.isnan(scale).any():
        raise ValueError(f"{path}: missing obj_file or x/y/z_scale")
    return Proxy(obj_file, np.array(ref, dtype=np.int64), np.array(w), np.array(d), scale)


def read_proxy_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A proxy .obj -> (vertices (n, 3), uvs (t, 2), faces (f, 4) int64, tex_faces (f, 4) int64).

    Triangles are stored as degenerate quads would be wrong, so all faces must be quads.
    """
    verts, uvs, faces, tfaces = [], [], [], []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        tag, _, rest = line.partition(" ")
        if tag == "v":
            verts.append(rest.split()[:3])
        elif tag == "vt":
            uvs.append(rest.split()[:2])
        elif tag == "f":
            pairs = [p.split("/") for p in rest.split()]
            if len(pairs) != 4:
                raise ValueError(f"{path}: expected quads, got a {len(pairs)}-gon")
            faces.append([p[0] for p in pairs])
            tfaces.append([p[1] for p in pairs])
    return (np.array(verts, dtype=np.float64), np.array(uvs, dtype=np.float64),
            np.array(faces, dtype=np.int64) - 1, np.array(tfaces, dtype=np.int64) - 1)


def fit_proxy(proxy: Proxy, base_vertices: np.ndarray) -> np.ndarray:
    """Proxy vertex positions (n, 3) on a base mesh whose vertices are (N, 3), same unit."""
    V = np.asarray(base_vertices, dtype=np.float64)
    a, b, s = proxy.scale_refs[:, 0].astype(int), proxy.scale_refs[:, 1].astype(int), proxy.scale_refs[:, 2]
    scale = np.abs(V[a, [0, 1, 2]] - V[b, [0, 1, 2]]) / s
    return np.einsum("nk,nkd->nd", proxy.weights, V[proxy.ref]) + proxy.offsets * scale


def split_eyes(points: np.ndarray, faces: np.ndarray) -> dict[str, np.ndarray]:
    """Vertex ids of the eye proxy's two sides: {"left": ids with x > 0, "right": ids with x < 0}.

    points (n, 3) in MPEG-4 axes (left eye at +x); faces (f, 4).  Every connected piece
    (eyeball, cornea shell) must lie wholly on one side of x = 0.
    """
    lab = vertex_components(len(points), faces)
    out = {"left": [], "right": []}
    for k in np.unique(lab):
        c = np.flatnonzero(lab == k)
        if points[c, 0].min() > 0:
            out["left"].append(c)
        elif points[c, 0].max() < 0:
            out["right"].append(c)
        else:
            raise ValueError("eye proxy: a piece straddles x = 0")
    if not out["left"] or not out["right"]:
        raise ValueError("eye proxy: expected pieces on both sides of x = 0")
    return {k: np.sort(np.concatenate(v)) for k, v in out.items()}


# Iris of materials/brown_eye.png, measured on the image (red-brown disc, holes filled):
# centre (u, v) per eyeball and radius in uv units.  Left eye = lower-left disc.
IRIS_UV = {"left": (0.2892, 0.2908), "right": (0.7052, 0.7029)}
IRIS_UV_RADIUS = 0.1138


def uv_to_surface(points: np.ndarray, tris: np.ndarray, uvs: np.ndarray, tex_tris: np.ndarray,
                  query: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Map uv points onto a textured triangle mesh.

    points (n, 3), tris (t, 3), uvs (m, 2), tex_tris (t, 3), query (q, 2)
    returns (positions (q, 3), triangle ids (q,), barycentric (q, 3)); ValueError if a
    query lies in no triangle.
    """
    A, B, C = (uvs[tex_tris[:, k]] for k in range(3))
    v0, v1 = B - A, C - A
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(den) > 1e-14
    pos, tid, bary = [], [], []
    for q in np.asarray(query, dtype=np.float64):
        w = q - A
        with np.errstate(divide="ignore", invalid="ignore"):
            b1 = (w[:, 0] * v1[:, 1] - w[:, 1] * v1[:, 0]) / den
            b2 = (v0[:, 0] * w[:, 1] - v0[:, 1] * w[:, 0]) / den
        b0 = 1 - b1 - b2
        inside = ok & (b0 >= -1e-9) & (b1 >= -1e-9) & (b2 >= -1e-9)
        hits = np.flatnonzero(inside)
        if len(hits) == 0:
            raise ValueError(f"uv {q} lies outside the mesh's texture layout")
        t = int(hits[0])
        bc = np.array([b0[t], b1[t], b2[t]])
        tid.append(t), bary.append(bc), pos.append(bc @ points[tris[t]])
    return np.array(pos), np.array(tid, dtype=np.int64), np.array(bary)


def gaze_rotation(centre: np.ndarray, pupil: np.ndarray) -> np.ndarray:
    """(3, 3) smallest rotation taking the direction centre->pupil onto +z."""
    d = (pupil - centre) / np.linalg.norm(pupil - centre)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(d, z)
    s, c = np.linalg.norm(axis), float(d @ z)
    if s < 1e-12:
        return np.eye(3)

    return axis_angle_matrix(axis / s, float(np.arctan2(s, c)))
