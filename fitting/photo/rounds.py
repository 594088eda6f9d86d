"""The label-and-deform rounds of the photo fit: from a start pose, label the grid junctions in each
view against the current shape, triangulate the labelled ones and deform the Face onto them,
coarse to fine, then rounds with the head's outline; and the masks the rounds work with (the
neck rim, the unlabelled ears, the whole head as occluder)."""

from __future__ import annotations

import time

import numpy as np

from fitting.photo.symmetry import mirror_targets
from headmodel.geometry import boundary_edges
from fitting.photo.grid_label import label_view
from fitting.photo.outline import outline_distance, outline_only_deform, outline_terms
from fitting.photo.projection import visible
from fitting.photo.triangulate import deform, deform_rbf, node_constraints
from fitting.rigid import transform_points
from headmodel.geometry import vertex_normals

__all__ = ["OUTLINE_REACH_PX", "PRE_ROUNDS", "PRE_ANCHOR", "MIN_ISLAND", "LABEL_MIN_COS", "occluder", "default_unlabelled",
           "unlabelled_mask", "rim_mask", "grow_mask", "fit_rounds", "refit_labels"]

OUTLINE_REACH_PX = 15.0
"""How far (px, along the silhouette's normal) a contour vertex looks for the photo's outline."""

PRE_ROUNDS = 2
"""Deformations onto the outline alone before the first labels, for a start the outline
refit made (see fitting.photo.pose.initial_pose)."""

PRE_ANCHOR = 1e-5
"""Weight holding each vertex to the start in those deformations (against the outline's 1)."""

MIN_ISLAND = 3
"""The last labelling of ``island_views`` drops contradicting islands of fewer labelled
junctions than this (fitting.photo.grid_islands.drop_islands)."""


LABEL_MIN_COS = 0.15
"""A grid node is labelled in a view when its normal faces the camera at least this much (cosine)."""


def occluder(scene, skin: str, M: np.ndarray):
    """The whole head placed by M (4, 4): V (m, 3), F (f, 3), and the rows that are the skin."""
    Vs, Fs, k, rows = [], [], 0, None
    for shape, m in scene.shapes():
        g = shape.geometry
        W = g.points @ m[:3, :3].T + m[:3, 3]
        Vs.append(W @ M[:3, :3].T + M[:3, 3])
        Fs.append(g.triangles() + k)
        if g.name == skin:
            rows = np.arange(k, k + len(W))
        k += len(W)
    return np.concatenate(Vs), np.concatenate(Fs).astype(np.int64), rows


def default_unlabelled(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool Face vertices the fit leaves unlabelled by default: the generic head's
    'ears' region grown by two rings over the triangles F (f, 3)."""
    return grow_mask(unlabelled_mask(None, n), F, 2)


def unlabelled_mask(mask, n: int) -> np.ndarray:
    """(n,) bool: the given mask, else the generic 'ears' region when it fits, else none."""
    if mask is not None:
        return np.asarray(mask, bool).reshape(n)
    try:
        from headmodel.generic import generic_regions

        ears = generic_regions().get("ears")
    except (OSError, KeyError, ValueError):
        ears = None
    return np.asarray(ears, bool) if ears is not None and len(ears) == n else np.zeros(n, bool)


def rim_mask(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool vertices on the boundary of the triangles F (f, 3) (the cut at the neck):
    their lines end at the silhouette, the junction there is a line end against the
    background, and one evenly spaced column looks like the next."""
    m = np.zeros(n, bool)
    m[boundary_edges(F).ravel()] = True
    return m


def grow_mask(mask: np.ndarray, F: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool mask grown by ``rings`` rings of mesh neighbours over triangles F (f, 3)."""
    m = mask.copy()
    for _ in range(rings):
        m[F[m[F].any(axis=1)].ravel()] = True
    return m


def fit_rounds(M0: np.ndarray, c: dict):
    """Label and deform from the start pose M0 (4, 4): the coarse-to-fine rounds, then the
    outline-only rounds.  c: the fit's shared state (see fit_neutral_to_photos).  returns
    rest (n, 3) the placed generic Face, Vcur (n, 3) the fit, labels {view: (J,)}, report."""

    cams, dets, outlines, gm, F, sec = c["cams"], c["dets"], c["outlines"], c["gm"], c["F"], c["sec"]
    rest = transform_points(M0, c["V0"])
    c = _with_mirror_normal(c, M0)
    occ_V, occ_F, face_rows = occluder(c["scene"], c["skin"], M0)
    Vcur = rest.copy()
    px0 = outline_distance(cams, outlines, rest, vertex_normals(rest, F), (occ_V, occ_F), c["on_outline"])
    labels = {v: np.full(len(d.points), -1, np.int64) for v, d in dets.items()}
    report: dict = {}
    for _ in range(PRE_ROUNDS if c["pre_outline"] else 0):
        # a start redone from the outline: the shape too (a wide face's cheeks) before the
        # first labels, from the outline alone
        occ_V[face_rows] = Vcur
        Vcur = outline_only_deform(cams, outlines, rest, Vcur, F, (occ_V, occ_F), c["on_outline"],
                                   2 * OUTLINE_REACH_PX, c["stiffness"], PRE_ANCHOR)
    n_label = len(c["spacing_px"])
    n_outline = c["outline_rounds"] if c["outline_weight"] > 0 else 0
    for k in range(n_label + n_outline):
        t = time.perf_counter()
        occ_V[face_rows] = Vcur
        if k < n_label:
            min_px = c["spacing_px"][k]
            labels = _label_views(cams, dets, Vcur, F, gm, (occ_V, occ_F), c["allowed"], (min_px, c["seed_px"]),
                                  {v: MIN_ISLAND if v in c["island_views"] and k == n_label - 1 else 1
                                   for v in dets}, last=k == n_label - 1)
        sec["label_s"] += time.perf_counter() - t
        t = time.perf_counter()
        # after the last labelling: outline rounds, the contour moves as the shape does
        out = outline_terms(cams, outlines, Vcur, F, (occ_V, occ_F), c["on_outline"], c["outline_weight"],
                            OUTLINE_REACH_PX)
        Vcur, report = _solve(cams, dets, labels, rest, Vcur, F, gm, c, out)
        sec["deform_s"] += time.perf_counter() - t
    occ_V[face_rows] = Vcur
    report["outline_px_initial_pose"] = px0
    report["outline_px"] = outline_distance(cams, outlines, Vcur, vertex_normals(Vcur, F), (occ_V, occ_F),
                                           c["on_outline"])
    return rest, Vcur, labels, report


def refit_labels(M0: np.ndarray, c: dict, rest: np.ndarray, Vcur: np.ndarray, labels: dict):
    """The end of :func:`fit_rounds` run again from other labels {view: (J,) int64} of the fit
    Vcur (n, 3) of the start M0 (4, 4) (rest (n, 3) its placed generic Face; c the fit's
    shared state): deformations onto them and the outline, the last labelling from that
    shape, and the outline rounds after it (fitting.photo.patch_shift: a patch moved a node
    off its fixed point).  returns Vcur (n, 3), labels {view: (J,)}, report."""
    cams, dets, outlines, gm, F = c["cams"], c["dets"], c["outlines"], c["gm"], c["F"]
    c = _with_mirror_normal(c, M0)
    occ_V, occ_F, face_rows = occluder(c["scene"], c["skin"], M0)
    n_outline = c["outline_rounds"] if c["outline_weight"] > 0 else 0
    report: dict = {}
    moved = max(1, n_outline)
    for k in range(moved + 1 + n_outline):
        occ_V[face_rows] = Vcur
        if k == moved:
            labels = _label_views(cams, dets, Vcur, F, gm, (occ_V, occ_F), c["allowed"],
                                  (c["spacing_px"][-1], c["seed_px"]),
                                  {v: MIN_ISLAND if v in c["island_views"] else 1 for v in dets}, last=True)
        out = outline_terms(cams, outlines, Vcur, F, (occ_V, occ_F), c["on_outline"], c["outline_weight"],
                            OUTLINE_REACH_PX)
        Vcur, report = _solve(cams, dets, labels, rest, Vcur, F, gm, c, out)
    occ_V[face_rows] = Vcur
    report["outline_px"] = outline_distance(cams, outlines, Vcur, vertex_normals(Vcur, F), (occ_V, occ_F),
                                           c["on_outline"])
    return Vcur, labels, report


def _with_mirror_normal(c: dict, M0: np.ndarray) -> dict:
    """The fit's shared state c with the start M0's (4, 4) left-right axis, the plane the
    mirror prior reflects in (fitting.photo.symmetry)."""
    x_axis = M0[:3, :3] @ np.array([1.0, 0.0, 0.0])
    return {**c, "mirror_normal": x_axis / np.linalg.norm(x_axis)}


def _label_views(cams, dets, Vcur, F, gm, occluder, allowed, spacing_px, min_island: dict,
                 last=False) -> dict:
    """{view: (J,) int64 labels} from the current Face Vcur (n, 3), F (f, 3); occluder (V (m, 3),
    F (f, 3)) the whole head; allowed (N,) bool grid nodes that may be labelled; spacing_px
    (least junction spacing, seed spacing) in px; min_island {view: int} (see grid_label.label_view); last:
    the last labelling, which also drops lone labels (grid_islands.drop_lone)."""
    occ_V, occ_F = occluder
    min_px, seed_px = spacing_px
    min_cos = LABEL_MIN_COS

    N = vertex_normals(Vcur, F)[gm.nodes]
    P = Vcur[gm.nodes]
    out = {}
    for v, cam in cams.items():
        near = visible(cam, occ_V, occ_F, P, N, min_cos=-0.1)
        ok = visible(cam, occ_V, occ_F, P, N, min_cos=min_cos) & allowed
        pred, _ = cam.project(P)
        out[v], _ = label_view(dets[v].points, dets[v].edges, pred, ok, gm.adj, min_spacing_px=min_px,
                               pred_near=near, seed_spacing_px=seed_px, min_island=min_island[v], lone=last)
    return out


def _solve(cams, dets, labels, rest, Vcur, F, gm, c: dict, outline=None):
    """Deformed Face (n, 3) and the triangulation report; c the fit's shared state (its w_single,
    stiffness and deformation).  outline: (vertex idx (k,), target
    (k, 3), ray (k, 3), weight (k,)) extra ray constraints (the occluding contour)."""
    w_single, stiffness, deformation = c["w_single"], c["stiffness"], c["deformation"]

    idx, tgt, ray, report = node_constraints(cams, labels, {v: d.points for v, d in dets.items()},
                                             Vcur[gm.nodes])
    w = np.where(np.abs(ray).sum(axis=1) > 0, w_single, 1.0)
    if len(idx) < 10:
        return Vcur, report
    if deformation == "rbf":
        return deform_rbf(rest, gm.nodes[idx], tgt), report
    h = gm.nodes[idx]
    n_tri = len(idx)
    if c.get("mirror_weight", 0.0) > 0 and c.get("twin") is not None:
        # the far half's depth along its rays from the near half's mirror image (fitting.photo.symmetry)
        k_m, t_m = mirror_targets(idx, tgt, ray, c["twin"], c["mirror_normal"])
        report["mirror_targets"] = int(len(k_m))
        h, tgt = np.concatenate([h, gm.nodes[k_m]]), np.concatenate([tgt, t_m])
        ray, w = np.concatenate([ray, np.zeros((len(k_m), 3))]), np.concatenate([w, np.full(len(k_m),
                                                                                      c["mirror_weight"])])
    if outline is not None and len(outline[0]):
        h, tgt = np.concatenate([h, outline[0]]), np.concatenate([tgt, outline[1]])
        ray, w = np.concatenate([ray, outline[2]]), np.concatenate([w, outline[3]])
        report["outline_constraints"] = int(len(outline[0]))
    if deformation == "rbf+biharmonic":
        # the RBF carries the motion through space (inner lips, eyelids: far along the mesh,
        # near in space); the soft biharmonic then meets the rays and points exactly
        return deform(deform_rbf(rest, gm.nodes[idx], tgt[:n_tri]), F, h, tgt, ray, w, stiffness), report
    return deform(rest, F, h, tgt, ray, w, stiffness), report
