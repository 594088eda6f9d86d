"""The photo tests' remaining single-draw figures, their draw taken from a seed (issue 14's audit).

Cases of bench/threshold_spread.py (which documents them and how to run them); each takes a
seed and returns the figures its test bounds.  Seed 1 is the test's own draw.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from _test_modules import test_module as _test_module
from fitting.photo.cameras import calibrate_pair, detect_board
from fitting.photo.fit_photos import default_unlabelled, fit_neutral_to_photos
from fitting.photo.grid_detect import paint_mask
from fitting.photo.texture import texel_surface
from headmodel.generic import load_generic_head
from headmodel.geometry import vertex_normals
from headmodel.makehuman.generic import load_generic
from headmodel.makehuman.identity import make_identity
from helpers.photo_truth import label_accuracy, load_truth
from subject.manifest import Board
from synth.grid import grid_edges
from synth.photos import PhotoSettings, make_photos
from synth.subject import SynthSettings, make_subject


def photo_fit(seed: int) -> dict:
    """test_fit_photos' cameras, front junctions and texture on synthetic person ``seed`` [1],
    made and fitted as the test's fixtures do (the texture baked, unlike photo_study's fits)."""
    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",))
    with tempfile.TemporaryDirectory() as d:
        subject, _ = make_subject(Path(d), f"synth_{seed:04d}", seed, s)
        scene, fps = load_generic_head()
        board = json.loads((subject / "truth" / "cameras.json").read_text())["board"]
        imgs = {v: iio.imread(subject / "photos" / f"{v}.png") for v in ("front", "side")}
        res = fit_neutral_to_photos(scene, fps, imgs["front"], imgs["side"], board, subject / "photos" / "cameras.json",
                                    paths=(subject / "photos" / "front.png", subject / "photos" / "side.png"))
        truth = load_truth(subject)
    m = res.metrics
    rel = res.cameras["side"].R @ res.cameras["front"].R.T
    rel_t = truth["cams"]["side"].R @ truth["cams"]["front"].R.T
    base = np.linalg.norm(res.cameras["side"].center - res.cameras["front"].center)
    base_t = np.linalg.norm(truth["cams"]["side"].center - truth["cams"]["front"].center)
    F = truth["scene"].node("Face").triangles()
    ears = default_unlabelled(F, len(truth["scene"].node("Face").points))[truth["nodes"]]
    acc = label_accuracy(res.labels["front"], res.junctions["front"], truth, "front", exclude=ears)
    face = res.scene.node("Face")
    tri, _ = texel_surface(face.tex_points, face.tex_triangles(), res.texture.shape[0])
    covered = tri >= 0
    return {"board rms px": float(m["board_reprojection_rms_px"]),
            "camera max px": float(max(m["cameras"][v]["reprojection_max_px"] for v in res.cameras)),
            "relative turn deg": float(np.degrees(np.arccos(np.clip((np.trace(rel.T @ rel_t) - 1) / 2, -1, 1)))),
            "baseline error mm": float(abs(base - base_t)),
            "front junction median px": float(acc["junction_error_px_median"]),
            "paint left in texture": float((paint_mask(res.texture) & covered).sum() / covered.sum()),
            "paint found, front": float(res.paint["front"].mean())}


def cameras_pair(seed: int) -> dict:
    """test_cameras' calibrated pair [board noise seeds 1 and 2; seed s draws 2s - 1 and 2s]."""
    t = _test_module("fitting/photo/test_cameras.py")
    Kf, Rf, tf = t._camera(-35.0)
    Ks, Rs, ts = t._camera(50.0, f=2500.0)
    imgs = {"front": t.render_board(Kf, Rf, tf, seed=2 * seed - 1), "side": t.render_board(Ks, Rs, ts, seed=2 * seed)}
    cj = {"cameras": {"front": {"K": Kf.tolist()}, "side": {"K": Ks.tolist(), "dist": [0, 0, 0, 0, 0]}}}
    views = calibrate_pair(imgs, t.BOARD, cj)
    rel = views["side"].camera.R @ views["front"].camera.R.T
    return {"relative turn deg": t._rot_err_deg(rel, Rs @ Rf.T),
            "side max px": float(views["side"].summary()["reprojection_max_px"]),
            "front max px": float(views["front"].summary()["reprojection_max_px"])}


def synth_photos(seed: int) -> dict:
    """tests/synth/test_photos.py's photographed person [identity rng 21, photo rng 22; seed s
    draws 19 + 2s and 20 + 2s]: the stated cameras against the board and the painted grid."""
    t = _test_module("synth/test_photos.py")
    g = load_generic()
    truth, _ = make_identity(np.random.default_rng(19 + 2 * seed), g)
    face = truth.node(g.face)
    fp = g.feature_points.get("9.3")
    grid = grid_edges(face.face_sizes, face.face_index, seed_vertex=getattr(fp, "vertex", None))
    ph = make_photos(truth, grid, np.random.default_rng(20 + 2 * seed), PhotoSettings(size=t.SIZE), face=g.face,
                     base_dir=g.base_dir)
    P = truth.world_points(g.face)
    n = vertex_normals(P, truth.node(g.face).triangles())
    deg = np.bincount(grid.ravel(), minlength=len(P))
    out = {}
    for view in ("front", "side"):
        found = detect_board(ph.images[view], Board())
        world = found.obj @ ph.board_pose[:3, :3].T + ph.board_pose[:3, 3]
        out[f"{view}: board corner max px"] = float(np.abs(ph.cameras[view].project(world)[0] - found.img).max())
        cam, paint = ph.cameras[view], ph.paint[view]
        nodes = np.flatnonzero(deg >= 3)
        _, ij, ok = t._visible(cam, ph.depth[view], ph.face_pixels[view], P[nodes], n[nodes])
        near = np.stack([paint[ij[ok, 1] + dy, ij[ok, 0] + dx] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], 1)
        out[f"{view}: nodes on paint"] = float((near.max(axis=1) > 0.5).mean())
        cross = np.flatnonzero(deg == 4)
        uv, ij, ok = t._visible(cam, ph.depth[view], ph.face_pixels[view], P[cross], n[cross])
        # the failure the bounds guard: a stated camera 1 px off (the crossings read 1 px aside)
        for name, shift in (("", (0.0, 0.0)), (" (camera 1 px off)", (1.0, 0.0))):
            errs = []
            u_off = uv[ok] + shift
            for (x, y), u in zip(np.round(u_off).astype(int), u_off):
                w = paint[y - 3:y + 4, x - 3:x + 4].astype(np.float64)
                yy, xx = np.mgrid[y - 3:y + 4, x - 3:x + 4]
                errs.append(np.hypot((w * xx).sum() / w.sum() - u[0], (w * yy).sum() / w.sum() - u[1]))
            out[f"{view}: crossing median px{name}"] = float(np.median(errs))
            out[f"{view}: crossing max px{name}"] = float(np.max(errs))
        out[f"{view}: crossings"] = float(len(errs))
        lum = ph.images[view].astype(np.float64).mean(axis=2)
        on, around = ph.paint[view] > 0.9, (ph.paint[view] == 0) & np.isfinite(ph.depth[view])
        out[f"{view}: lines / around"] = float(lum[on].mean() / lum[around].mean())
    return out
