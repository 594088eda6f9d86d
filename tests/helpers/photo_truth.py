"""Ground truth of a synthetic photo subject for the photo-fitting tests and bench.

Not part of the pipeline: reads SUBJECT/truth/ (cameras.json, grid.npz, neutral.wrl) and
gives, per view, the true pixel position and visibility of every grid node.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import imageio.v3 as iio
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
    camera (cos > min_cos) and the first surface hit along the ray (within tol_mm: where the
    lips or lids touch, the other side's skin is that close)."""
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


def label_accuracy(labels: np.ndarray, junctions: np.ndarray, truth: dict, view: str,
                   exclude: np.ndarray | None = None, min_spacing: float = 6.0) -> dict:
    """How right a view's labels are.

    labels (J,) grid-node index (into truth['nodes']) or -1; junctions (J, 2) px;
    exclude (N,) bool nodes left out of the 'resolvable' set (e.g. the ears).
    A label is correct when, of the nodes whose paint can show (facing the camera, at most
    3 mm behind the first surface), the one projecting nearest to its junction is that node.
    'resolvable': visible nodes at least min_spacing px from the next visible node."""
    from scipy.spatial import cKDTree

    from fitting.photo.grid_label import local_spacing

    tuv, tvis = visible_nodes(truth, view)
    # candidates for "which node is this junction": also nodes just behind a touching lip or
    # lid, or at a grazing angle, whose paint still shows
    _, cand = visible_nodes(truth, view, min_cos=0.0, tol_mm=3.0)
    cand |= tvis
    sp = np.full(len(tuv), np.inf)
    sp[tvis] = local_spacing(tuv[tvis])
    L = np.flatnonzero(labels >= 0)
    a = labels[L]
    idx = np.flatnonzero(cand)
    _, n = cKDTree(tuv[cand]).query(junctions[L])
    correct = cand[a] & (idx[n] == a)
    res = tvis & (sp >= min_spacing)
    if exclude is not None:
        res &= ~exclude
    got = np.zeros(len(tuv), bool)
    got[a[correct]] = True
    err = np.linalg.norm(junctions[L] - tuv[a], axis=1)[correct]
    return {"labelled": int(len(L)), "correct_share": float(correct.mean()) if len(L) else 0.0,
            "visible": int(tvis.sum()), "visible_labelled_share": float(got[tvis].mean()),
            "resolvable": int(res.sum()), "resolvable_labelled_share": float(got[res].mean()),
            "junction_error_px_median": float(np.median(err)) if len(err) else None,
            "junction_error_px_p95": float(np.percentile(err, 95)) if len(err) else None}


def shape_errors(res, truth: dict, truth_dir) -> dict:
    """Face-region surface and vertex errors and feature-point errors of a PhotoFitResult in
    the truth frame (board frame mapped by the true board pose), mm."""
    import json

    from headmodel.feature_points import feature_point_positions
    from headmodel.generic import generic_regions, load_generic_head
    from headmodel.surface_distance import point_to_surface

    G = truth["board_to_world"] @ np.linalg.inv(res.board_to_model)
    Vf = res.scene.world_points("Face") @ G[:3, :3].T + G[:3, 3]
    Vt = truth["scene"].world_points("Face")
    Ft = truth["scene"].node("Face").triangles()
    face = generic_regions()["face"]
    d = point_to_surface(Vf[face], Vt, Ft)[0]
    ve = np.linalg.norm(Vf - Vt, axis=1)[face]
    tp = json.loads((Path(truth_dir) / "feature_points.json").read_text())["positions"]
    _, fps = load_generic_head()
    fp = feature_point_positions(res.scene, fps)
    e = np.array([np.linalg.norm(G[:3, :3] @ fp[k] + G[:3, 3] - np.array(tp[k])) for k in fp if k in tp])
    return {"face_fit_to_truth_mm_median": float(np.median(d)), "face_fit_to_truth_mm_p95": float(np.percentile(d, 95)),
            "face_vertex_error_mm_median": float(np.median(ve)), "face_vertex_error_mm_p95": float(np.percentile(ve, 95)),
            "feature_point_error_mm_median": float(np.median(e)), "feature_points": int(len(e))}


def photo_subject(root, seed: int, **photo_changes):
    """(subject folder, truth as load_truth) of synthetic person ``seed`` photographed (a neutral
    from photos, one capture), photo_changes: synth.photos.PhotoSettings fields to change."""
    from synth.photos import PhotoSettings
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",), photos=replace(PhotoSettings(), **photo_changes))
    subject, _ = make_subject(root, f"synth_{seed:04d}", seed, s)
    return subject, load_truth(subject)


def fit_synthetic_photos(tmp_path, seed: int, jpeg_quality: int | None = None, cameras: bool = True,
                         **photo_changes):
    """(subject, scene, fps, truth, imgs, res, acc): synthetic person ``seed`` photographed,
    fitted from its photos, and the share of right labels per view (ears left out).
    jpeg_quality: fit the photos as the subject's own writer stores them in JPEG (4:2:0);
    cameras: give the fit the subject's photos/cameras.json (else the board calibrates);
    photo_changes: synth.photos.PhotoSettings fields to change (paint_color, clothing, ...)."""
    from fitting.photo.fit_photos import default_unlabelled, fit_neutral_to_photos
    from headmodel.generic import load_generic_head

    subject, truth = photo_subject(tmp_path, seed, **photo_changes)
    scene, fps = load_generic_head()
    imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
    if jpeg_quality is not None:
        from synth.files import write_image

        imgs = {v: iio.imread(write_image(Path(tmp_path) / f"{v}_q{jpeg_quality}", im, "jpg", jpeg_quality))
                for v, im in imgs.items()}
    res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], truth["board"],
                                subject / "photos" / "cameras.json" if cameras else None, texture=False)
    F = truth["scene"].node("Face").triangles()
    ears = default_unlabelled(F, len(truth["scene"].node("Face").points))[truth["nodes"]]
    acc = {v: label_accuracy(res.labels[v], res.junctions[v], truth, v, exclude=ears)["correct_share"]
           for v in ("front", "side")}
    return subject, scene, fps, truth, imgs, res, acc
