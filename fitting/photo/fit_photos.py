"""The neutral fit from a front and a side photo of a head with the generic head's grid painted on.

``fit_neutral_to_photos`` composes the stages, each in its own module:
cameras from the ChArUco board in both photos (photo_cameras) -> painted grid junctions and
graph (grid_detect) -> the head's outline in each photo (photo_outline) -> the generic head
placed in the board frame (photo_pose; redone from the outline when the grid's pose is off
it; the outline's starts are the fallbacks when a start labels poorly, photo_starts) ->
iterate: label the junctions from the current model's projection (grid_label), triangulate
nodes seen twice and hold nodes seen once to their ray (photo_triangulate), hold the
occluding contour to the outline's rays (photo_outline), deform the generic Face smoothly
onto them -> the labelling checked (photo_checks: too few junctions labelled is refused)
-> eyes, teeth, tongue, hair and Transform centres carried along (carry_along) -> texture
from both photos (photo_texture) -> metrics.

The model frame is the generic head's, as for a scan: the rigid motion that best aligns the
fitted Face with the generic Face takes the board frame to model coordinates
(``board_to_model``), and the cameras are reported in both frames.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fitting.scan.fit_scan import FitResult, working_skin

__all__ = ["PhotoFitResult", "fit_neutral_to_photos", "default_unlabelled"]


@dataclass
class PhotoFitResult(FitResult):
    """FitResult (scene, scan_to_model = board_to_model (4, 4), metrics, residual_mm,
    vertex_colors) plus: texture (H, W, 3) uint8 in the Face's texture layout or None;
    cameras {view: Camera in model coordinates}; labels {view: (J,) int64 grid-node index
    per junction or -1}; junctions {view: (J, 2) px}; grid_nodes (N,) int64 Face vertices;
    board_to_model (4, 4); paint {view: (H, W) bool detected paint}."""

    texture: np.ndarray | None = None
    cameras: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)
    junctions: dict = field(default_factory=dict)
    grid_nodes: np.ndarray | None = None
    board_to_model: np.ndarray | None = None
    paint: dict = field(default_factory=dict)


def fit_neutral_to_photos(scene_generic, feature_points: dict, front_img: np.ndarray, side_img: np.ndarray,
                          board_settings, cameras_json=None, *, paths=None, grid_edges: np.ndarray | None = None,
                          skin: str = "Face", spacing_px=(14.0, 10.0, 7.0, 7.0), single_view_weight: float = 0.5,
                          stiffness: float = 1.0, texture: bool = True, texture_size: int = 1024,
                          unlabelled: np.ndarray | None = None, deformation: str = "biharmonic",
                          seed_spacing_px: float = 12.0, island_views=("front",), outline_weight: float = 0.1,
                          outline_rounds: int = 2) -> PhotoFitResult:
    """Fit the generic head to two gridded photos.

    scene_generic : the generic Scene (not modified); feature_points : label -> FeaturePoint
    front_img, side_img : (H, W, 3) uint8 RGB (alpha dropped); board_settings : the
    manifest's board (object or dict: squares_x, squares_y, square_mm, marker_mm, dictionary)
    cameras_json : dict or path with intrinsics per view ({"cameras": {"front": {"K": ...}}})
    paths : (front, side) file paths for messages; grid_edges : (G, 2) painted Face edges
    (default :func:`headmodel.grid.generic_grid`); spacing_px : one label/deform round per
    entry, labelling only nodes predicted at least that far (px) from the next: coarse to
    fine, so dense grid areas are labelled only once the model projects close to them; not
    below 7: nodes 6 px apart (under the nose) are one merged junction of the paint;
    unlabelled : (V,) bool Face vertices never labelled (default the generic head's 'ears'
    region: ear folds hide and crowd their grid, wrong labels there cost more than they give;
    and the Face's boundary, the cut at the neck: see :func:`_rim`);
    deformation : 'biharmonic' (default: soft biharmonic from the placed generic head,
    meeting points and rays), 'rbf' (thin-plate RBF of the node motion) or 'rbf+biharmonic'
    (the RBF first, then the biharmonic); the bench compares them;
    seed_spacing_px : nodes closer than this to the next start no labels of their own, they
    are reached by propagation along the photo's junction graph;
    island_views : views whose last labelling drops islands of fewer than MIN_ISLAND
    junctions that contradict the rest (``grid_islands.drop_islands``): a pair labelled one
    row off; the side photo sees much of its grid in short pieces, correct ones, so not there;
    outline_weight : weight of each occluding-contour vertex held to the ray through the
    photo's head outline (fitting.photo.outline; 0 leaves the outline out), in every round
    and in outline_rounds more deformations after the last labelling (the contour moves as
    the shape does).
    InputError naming the photo when its board is unusable, its grid is not found, or the
    best start's labels take up too few junctions (fitting.photo.checks)."""
    from fitting.photo.fit_steps import (_best_start_rounds, _labels_allowed, _outline_vertices, _place_generic,
                                          _read_photos, _texture, _to_model_frame)
    from fitting.photo.checks import check_grid, check_labelling, check_outline
    from fitting.photo.pose import grid_model
    from headmodel.grid import generic_grid

    sec: dict[str, float] = {}
    images = {"front": _rgb(front_img), "side": _rgb(side_img)}
    names = {v: Path(p).name for v, p in zip(images, paths)} if paths else None
    boards, cams, dets, outlines = _read_photos(images, board_settings, cameras_json, names, sec)

    t = time.perf_counter()
    scene, ifs, Mskin, V0, F = working_skin(scene_generic, skin)
    edges = generic_grid(ifs, feature_points) if grid_edges is None else np.asarray(grid_edges, np.int64)
    gm = grid_model(edges, len(V0))
    allowed = _labels_allowed(gm, unlabelled, F, len(V0))
    on_outline = _outline_vertices(scene, skin, V0, F, unlabelled)
    M0, pose_info = _place_generic(scene, cams, dets, outlines, V0, F, edges, on_outline, outline_weight)
    sec["initial_pose_s"] = time.perf_counter() - t

    ctx = dict(scene=scene, skin=skin, V0=V0, F=F, cams=cams, dets=dets, outlines=outlines, gm=gm, allowed=allowed,
               on_outline=on_outline, spacing_px=spacing_px, seed_px=seed_spacing_px, island_views=island_views,
               w_single=single_view_weight, stiffness=stiffness, deformation=deformation,
               outline_weight=outline_weight, outline_rounds=outline_rounds, sec=sec)
    sec["label_s"] = sec["deform_s"] = 0.0
    # the grid's own pose first, or the outline's when the grid's is off the outline; the
    # others (outline starts) run only when the first's labels cover poorly (a start one
    # column off leaves a cheek unlabelled or wrongly labelled): photo_starts.best_start
    n_j = {v: len(d.points) for v, d in dets.items()}
    (M0, rest, Vcur, labels, report), tried = _best_start_rounds(M0, pose_info, ctx, n_j, sec)
    check_grid(labels, dets, names)
    report["labelling"] = check_labelling(labels, n_j, names, tried)
    check_outline(report["outline_px"], names)
    A, how = _to_model_frame(scene, ifs, skin, Mskin, M0, V0, Vcur, sec)
    tex, colors = _texture(ifs, Vcur, cams, images, dets, texture_size, sec) if texture else (None, None)

    cams_model = {v: _camera_in(c, A) for v, c in cams.items()}
    metrics = _metrics(boards, cams_model, dets, labels, report, gm, A, how)
    metrics.update(_fapu(scene, feature_points))
    metrics["stage_seconds"] = {k: round(v, 3) for k, v in sec.items()}
    metrics["total_seconds"] = round(sum(sec.values()), 3)
    return PhotoFitResult(scene, A, metrics, None, colors, tex, cams_model, labels,
                          {v: d.points for v, d in dets.items()}, gm.nodes, A,
                          {v: d.mask for v, d in dets.items()})


OUTLINE_REACH_PX = 15.0
"""How far (px, along the silhouette's normal) a contour vertex looks for the photo's outline."""

PRE_ROUNDS = 2
"""Deformations onto the outline alone before the first labels, for a start the outline
refit made (see photo_pose.initial_pose)."""

PRE_ANCHOR = 1e-5
"""Weight holding each vertex to the start in those deformations (against the outline's 1)."""

MIN_ISLAND = 3
"""The last labelling of ``island_views`` drops contradicting islands of fewer labelled
junctions than this (fitting.photo.grid_islands.drop_islands)."""

def _rgb(img: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 from gray, RGB or RGBA."""
    a = np.asarray(img)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    return np.ascontiguousarray(a[..., :3]).astype(np.uint8)


def _occluder(scene, skin: str, M: np.ndarray):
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
    return _grow(_unlabelled(None, n), F, 2)


def _unlabelled(mask, n: int) -> np.ndarray:
    """(n,) bool: the given mask, else the generic 'ears' region when it fits, else none."""
    if mask is not None:
        return np.asarray(mask, bool).reshape(n)
    try:
        from headmodel.generic import generic_regions

        ears = generic_regions().get("ears")
    except (OSError, KeyError, ValueError):
        ears = None
    return np.asarray(ears, bool) if ears is not None and len(ears) == n else np.zeros(n, bool)


def _rim(F: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool vertices on the boundary of the triangles F (f, 3) (the cut at the neck):
    their lines end at the silhouette, the junction there is a line end against the
    background, and one evenly spaced column looks like the next."""
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    u, c = np.unique(e, axis=0, return_counts=True)
    m = np.zeros(n, bool)
    m[u[c == 1].ravel()] = True
    return m


def _grow(mask: np.ndarray, F: np.ndarray, rings: int) -> np.ndarray:
    """(n,) bool mask grown by ``rings`` rings of mesh neighbours over triangles F (f, 3)."""
    m = mask.copy()
    for _ in range(rings):
        m[F[m[F].any(axis=1)].ravel()] = True
    return m


def _rounds(M0: np.ndarray, c: dict):
    """Label and deform from the start pose M0 (4, 4): the coarse-to-fine rounds, then the
    outline-only rounds.  c: the fit's shared state (see fit_neutral_to_photos).  returns
    rest (n, 3) the placed generic Face, Vcur (n, 3) the fit, labels {view: (J,)}, report."""
    from fitting.photo.outline import outline_distance, outline_only_deform, outline_terms
    from fitting.rigid import transform_points
    from headmodel.geometry import vertex_normals

    cams, dets, outlines, gm, F, sec = c["cams"], c["dets"], c["outlines"], c["gm"], c["F"], c["sec"]
    rest = transform_points(M0, c["V0"])
    occ_V, occ_F, face_rows = _occluder(c["scene"], c["skin"], M0)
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
            labels = _label_views(cams, dets, Vcur, F, gm, occ_V, occ_F, c["allowed"], min_px, c["seed_px"],
                                  {v: MIN_ISLAND if v in c["island_views"] and k == n_label - 1 else 1
                                   for v in dets}, last=k == n_label - 1)
        sec["label_s"] += time.perf_counter() - t
        t = time.perf_counter()
        # after the last labelling: outline rounds, the contour moves as the shape does
        out = outline_terms(cams, outlines, Vcur, F, (occ_V, occ_F), c["on_outline"], c["outline_weight"],
                            OUTLINE_REACH_PX)
        Vcur, report = _solve(cams, dets, labels, rest, Vcur, F, gm, c["w_single"], c["stiffness"],
                              c["deformation"], out)
        sec["deform_s"] += time.perf_counter() - t
    occ_V[face_rows] = Vcur
    report["outline_px_initial_pose"] = px0
    report["outline_px"] = outline_distance(cams, outlines, Vcur, vertex_normals(Vcur, F), (occ_V, occ_F),
                                           c["on_outline"])
    return rest, Vcur, labels, report


def _label_views(cams, dets, Vcur, F, gm, occ_V, occ_F, allowed, min_px, seed_px, min_island: dict,
                 min_cos=0.15, last=False) -> dict:
    """{view: (J,) int64 labels} from the current Face Vcur (n, 3), F (f, 3); allowed (N,) bool
    grid nodes that may be labelled; min_island {view: int} (see grid_label.label_view); last:
    the last labelling, which also drops lone labels (grid_islands.drop_lone)."""
    from fitting.photo.grid_label import label_view
    from fitting.photo.pose import visible
    from headmodel.geometry import vertex_normals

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


def _solve(cams, dets, labels, rest, Vcur, F, gm, w_single, stiffness, deformation, outline=None):
    """Deformed Face (n, 3) and the triangulation report.  outline: (vertex idx (k,), target
    (k, 3), ray (k, 3), weight (k,)) extra ray constraints (the occluding contour)."""
    from fitting.photo.triangulate import deform, deform_rbf, node_constraints

    idx, tgt, ray, report = node_constraints(cams, labels, {v: d.points for v, d in dets.items()},
                                             Vcur[gm.nodes])
    w = np.where(np.abs(ray).sum(axis=1) > 0, w_single, 1.0)
    if len(idx) < 10:
        return Vcur, report
    if deformation == "rbf":
        return deform_rbf(rest, gm.nodes[idx], tgt), report
    h = gm.nodes[idx]
    if outline is not None and len(outline[0]):
        h, tgt = np.concatenate([h, outline[0]]), np.concatenate([tgt, outline[1]])
        ray, w = np.concatenate([ray, outline[2]]), np.concatenate([w, outline[3]])
        report["outline_constraints"] = int(len(outline[0]))
    if deformation == "rbf+biharmonic":
        # the RBF carries the motion through space (inner lips, eyelids: far along the mesh,
        # near in space); the soft biharmonic then meets the rays and points exactly
        return deform(deform_rbf(rest, gm.nodes[idx], tgt[:len(idx)]), F, h, tgt, ray, w, stiffness), report
    return deform(rest, F, h, tgt, ray, w, stiffness), report


def _camera_in(cam, A: np.ndarray):
    """The Camera (board frame) re-expressed for model coordinates X_m = A X_b."""
    from headmodel.camera import Camera

    R = cam.R @ A[:3, :3].T
    return Camera(cam.K, R, cam.t - R @ A[:3, 3], cam.width, cam.height, cam.near, cam.far)


def _metrics(boards, cams_model, dets, labels, report, gm, A, how) -> dict:
    cams = {}
    for v, b in boards.items():
        s = b.summary()
        c = cams_model[v]
        s.update({"R_model": c.R.tolist(), "t_model_mm": c.t.tolist(), "center_model_mm": c.center.tolist()})
        cams[v] = s
    rms = [c["reprojection_rms_px"] for c in cams.values()]
    labelled = {v: int((lab >= 0).sum()) for v, lab in labels.items()}
    union = set()
    for lab in labels.values():
        union |= set(lab[lab >= 0].tolist())
    return {
        "cameras": cams,
        "board_reprojection_rms_px": float(max(rms)),
        "grid_junctions": {v: int(len(d.points)) for v, d in dets.items()},
        "grid_junctions_labelled": labelled,
        "grid_junctions_labelled_share": {v: labelled[v] / max(1, len(dets[v].points)) for v in dets},
        "grid_nodes": int(len(gm.nodes)),
        "grid_nodes_labelled_share": len(union) / max(1, len(gm.nodes)),
        **report,
        "board_to_model": A.tolist(),
        "carried_meshes": how,
    }


def _fapu(scene, fps) -> dict:
    from headmodel.feature_points import fapu_from_points, feature_point_positions

    try:
        return {"fapu_mm": fapu_from_points(feature_point_positions(scene, fps))}
    except (KeyError, TypeError, ValueError):
        return {}
