"""The neutral stage of a build: subject manifest -> fitted, textured neutral head.

Writes into a working folder (the caller swaps it in atomically): ``<name>.wrl``, its
textures, ``fit_front.png``, ``fit_side.png``, ``fit_residual.png``, and returns the metrics
that go into ``metrics.json`` (units in every key; ``scan_to_model`` for scans, the cameras
for photos).
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.errors import InputError, about
from headmodel.feature_points import scene_fapu
from fitting.photo.texture_bake import bake_corner_colors, fill_empty_texels
from fitting.scan.cleaning import load_scan
from fitting.scan.confidence import FitRefused, check_confidence, write_refusal_picture
from fitting.scan.fit_scan import fit_neutral_to_scan
from fitting.scan.inspect import scan_frame_picture
from headmodel.formats import vrml97
from headmodel.generic import generic_dir, generic_regions, load_generic_head
from headmodel.render import add_colorbar, add_title, heat_colors, render_arrays, render_scene, save_png, scene_camera
from pipeline.landmark_orders import read_landmarks

__all__ = ["NeutralFit", "fit_neutral", "set_world_info", "write_neutral"]

SKIN_TEXTURE_SIZE = 1024


@dataclass
class NeutralFit:
    """scene: the fitted model; feature_points: label -> FeaturePoint (generic's, valid on
    the fit); fapu: the fitted model's FAPU distances (mm); scan_to_model (4, 4) or None;
    metrics: JSON-ready; residual_mm: (V_face,) or None; vertex_colors: (V_face, 3) or None."""

    scene: object
    feature_points: dict
    fapu: dict
    scan_to_model: np.ndarray | None
    metrics: dict
    residual_mm: np.ndarray | None = None
    vertex_colors: np.ndarray | None = None
    texture: np.ndarray | None = None       # (H, W, 3) uint8 in the Face's UV layout (photos)
    upright: object = None                  # fitting.scan.frame.UprightScan: frame, unit, head cut (scans)


def fit_neutral(subject, log=print, *, refusal_png: Path | None = None) -> NeutralFit:
    """Fit the generic head to the subject's neutral scan or photos; a scan fit refused as
    likely wrong draws ``refusal_png`` (fit_failed.png: the scan, the frame found) first."""

    generic, fps = load_generic_head()
    face_mask = generic_regions()["face"]
    if subject.neutral_scan is not None:
        try:
            fit = _fit_scan(subject, generic, fps, face_mask, log)
        except FitRefused as e:
            # the picture is the one thing a refusal leaves, and only when a frame was found
            if refusal_png is not None and e.upright is not None:
                Path(refusal_png).parent.mkdir(parents=True, exist_ok=True)
                if write_refusal_picture(refusal_png, e):
                    log(f"wrote {refusal_png}")
            raise
        source = f"the neutral scan {_relative(subject.neutral_scan, subject.root)}"
    else:
        fit = _fit_photos(subject, generic, fps, log)
        source = (f"the neutral photos {_relative(subject.neutral_photos.front, subject.root)} and "
                  f"{_relative(subject.neutral_photos.side, subject.root)}")
    set_world_info(fit.scene, subject.name, subject.root.name, source)
    return fit


def _relative(path: Path, root: Path) -> str:
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return Path(path).name


def set_world_info(scene, name: str, subject: str, source: str) -> None:
    """Title and info of the fitted model's WorldInfo, which the fit copied from the
    generic head: only what holds for this head.  The generic's origin is its feature point
    7.1 (the HeadX pivot), but the fit places a person where the generic head, scaled about
    its eyes' midpoint, would sit (docs/README.md), so the pivot moves off the origin."""
    scene.title = f"HeadForge model {name}, fitted from {subject}"
    info = [f"HeadForge generic head (MakeHuman hm08 assets, CC0) fitted to {source} of subject {subject}",
            "units mm; y up, face looks along +z, +x is the face's own left"]
    pivot = _pivot(scene, "HeadX")
    if pivot is not None and np.linalg.norm(pivot) < 0.01:
        info[1] += "; origin at feature point 7.1"
    elif pivot is not None:
        info.append("origin: the generic head's frame (the person placed where the generic head, scaled "
                    "about its eyes' midpoint, would sit); feature point 7.1 (the HeadX pivot) at "
                    f"({pivot[0]:.2f}, {pivot[1]:.2f}, {pivot[2]:.2f})")
    scene.info = info


def _pivot(scene, name: str):
    """World position (3,) of Transform ``name``'s centre, or None without that Transform."""
    try:
        node = scene.node(name)
        world = scene.world_matrix(name) @ np.linalg.inv(node.matrix())
    except (KeyError, AttributeError):
        return None
    return world[:3, :3] @ (np.asarray(node.translation) + np.asarray(node.center)) + world[:3, 3]


def _fit_scan(subject, generic, fps, face_mask, log) -> NeutralFit:
    t = time.perf_counter()
    log(f"reading scan {subject.neutral_scan.name} ({subject.units})")
    scan = load_scan(subject.neutral_scan, subject.units)
    landmarks = read_landmarks(subject.landmarks) if subject.landmarks else None
    log(f"fitting the generic head to {len(scan):,} scan points"
        + (f" with {len(landmarks)} given landmarks" if landmarks else " (automatic features)"))
    try:
        with about(subject.neutral_scan):
            res = fit_neutral_to_scan(generic, fps, scan, landmarks, face_mask=face_mask)
        res.metrics["confidence"] = check_confidence(res.metrics, upright=res.upright, path=subject.neutral_scan)
    except FitRefused:
        raise
    except InputError as e:  # found no face: refused as such, with what was seen if anything
        raise FitRefused(str(e).split(": ", 1)[-1] if e.path else str(e), path=subject.neutral_scan) from None
    scan_frame = res.metrics.get("scan_frame", {})
    log(f"scan frame {scan_frame.get('frame')}, unit {scan_frame.get('unit')}, "
        f"confidence {res.metrics['confidence']['confidence']:.2f}")
    metrics = dict(res.metrics)
    metrics["scan_to_model"] = np.asarray(res.scan_to_model).tolist()
    found = {v: how for v, how in (metrics.get("grid_paint") or {}).items() if how.startswith("found")}
    if found:
        log("the grid's paint is not the default dark blue; " + "; ".join(f"{v} photo: {how}" for v, how in found.items()))
    metrics["fit_total_s"] = time.perf_counter() - t
    fapu = metrics.get("fapu_mm") or scene_fapu(res.scene, fps)
    return NeutralFit(res.scene, fps, fapu, res.scan_to_model, metrics, res.residual_mm, res.vertex_colors,
                      upright=res.upright)


def _fit_photos(subject, generic, fps, log) -> NeutralFit:
    try:
        from fitting.photo.fit_photos import PhotoFitOptions, fit_neutral_to_photos
    except ImportError:
        raise InputError("photo subjects are not supported by this build (fitting.photo.fit_photos missing)",
                         path=subject.root / "subject.toml") from None
    import imageio.v3 as iio

    t = time.perf_counter()
    log(f"fitting the generic head to photos {subject.neutral_photos.front.name} + {subject.neutral_photos.side.name}")
    front = iio.imread(subject.neutral_photos.front)
    side = iio.imread(subject.neutral_photos.side)
    cams = json.loads(Path(subject.cameras).read_text()) if subject.cameras else None
    # the far half's depth from the near half's mirror image unless the subject says otherwise
    mirror = PhotoFitOptions.mirror_weight if subject.symmetric else 0.0
    res = fit_neutral_to_photos(generic, fps, front, side, subject.board, cams,
                                paths=(subject.neutral_photos.front, subject.neutral_photos.side), mirror_weight=mirror,
                                progress=log)
    metrics = dict(res.metrics)
    if "photo_upscale" in metrics:
        log(f"kept the fit on the photos resampled {metrics['photo_upscale']:g} times finer (both paints were refused "
            "on the photos as they are)")
    elif "grid_paint_retried" in metrics:
        log("kept the fit along the second paint (the first was refused)")
    if "patch_moved" in metrics:
        m = metrics["patch_moved"]
        moved = ", ".join(f"{x['junctions']} in the {x['view']} photo" for x in m["moves"])
        log(f"moved patches of labelled junctions one node along the grid ({moved}): the grid's lines off the paint "
            f"said they were a node off (headroom {m['headroom_before']:.2f} -> {m['headroom']:.2f})")
    conf = metrics.get("confidence") or {}
    if "headroom" in conf:
        off = ", ".join(f"{v} {d['share']:.1%}" for v, d in sorted(conf.get("off_paint", {}).items()))
        log(f"photo fit confidence: headroom {conf['headroom']:.2f} (1 nothing off, 0 at the refusal bound); "
            f"grid lines off the paint {off}; squeezed {conf.get('squeezed', {}).get('share', 0.0):.2%}")
    log("the far half's depth (seen by the front photo alone): "
        + (f"from the near half's mirror image ({metrics.get('mirror_targets', 0)} grid nodes)" if mirror > 0 else
           "the generic head's (symmetric = false)"))
    found = {v: how for v, how in (metrics.get("grid_paint") or {}).items() if how.startswith("found")}
    if found:
        log("the grid's paint is not the default dark blue; " + "; ".join(f"{v} photo: {how}" for v, how in found.items()))
    metrics["fit_total_s"] = time.perf_counter() - t
    fapu = metrics.get("fapu_mm") or scene_fapu(res.scene, fps)
    return NeutralFit(res.scene, fps, fapu, None, metrics, getattr(res, "residual_mm", None),
                      getattr(res, "vertex_colors", None), getattr(res, "texture", None))


def write_neutral(fit: NeutralFit, name: str, out: Path, *, backend: str = "auto") -> None:
    """``<name>.wrl`` with its textures, and the fit previews, into folder ``out``."""

    scene = fit.scene
    for shape, _ in scene.shapes():
        app = shape.appearance
        if app is None or not app.texture_url:
            continue
        src = generic_dir() / app.texture_url
        if shape.geometry.name == "Face" and fit.texture is not None:
            from headmodel.render import save_png

            app.texture_url = f"{name}_skin.png"        # the photos, projected and blended
            save_png(out / app.texture_url, np.asarray(fit.texture, dtype=np.uint8)[..., :3])
        elif shape.geometry.name == "Face" and fit.vertex_colors is not None:
            app.texture_url = f"{name}_skin.png"
            _bake_skin(shape.geometry, fit.vertex_colors, src, out / app.texture_url)
        elif src.is_file():
            shutil.copyfile(src, out / app.texture_url)
    vrml97.write(scene, out / f"{name}.wrl")
    _previews(fit, name, out, backend)


def _bake_skin(face, vertex_colors, generic_texture: Path, path: Path) -> None:
    import imageio.v3 as iio

    tris, ttris = face.triangles(), face.tex_triangles()
    colors = np.asarray(vertex_colors, dtype=np.float64)
    known = np.all(np.isfinite(colors[tris]), axis=(1, 2))
    base = iio.imread(generic_texture)[..., :3] if generic_texture.is_file() else None
    if base is not None and base.shape[:2] != (SKIN_TEXTURE_SIZE, SKIN_TEXTURE_SIZE):
        from PIL import Image

        base = np.asarray(Image.fromarray(base).resize((SKIN_TEXTURE_SIZE, SKIN_TEXTURE_SIZE)))
    img, covered = bake_corner_colors(face.tex_points, ttris[known], colors[tris[known]],
                                      SKIN_TEXTURE_SIZE, fallback=base)
    if base is None:
        img = fill_empty_texels(img, covered)
    save_png(path, img)


def _previews(fit: NeutralFit, name: str, out: Path, backend: str) -> None:
    if fit.upright is not None:  # what the fit saw in the scan: frame, unit, head cut
        scan_frame_picture(out / "scan_frame.png", fit.upright, title=f"{name}: the scan as the fit saw it")

    for view in ("front", "side"):
        img = render_scene(fit.scene, view, size=(512, 512), backend=backend, base_dir=out)
        save_png(out / f"fit_{view}.png", add_title(img, f"{name}: fitted neutral, {view}"))
    if fit.residual_mm is not None:
        face = fit.scene.node("Face")
        V = fit.scene.world_points("Face")
        r = np.asarray(fit.residual_mm, dtype=np.float64)
        colors = heat_colors(r, 0.0, 1.0, "magma")
        img = render_arrays(V, face.triangles(), scene_camera(fit.scene, "front", (512, 512)),
                            colors=colors, backend=backend)
        img = add_colorbar(add_title(img, f"{name}: scan-to-fit residual"), 0.0, 1.0, "magma", label="mm")
        save_png(out / "fit_residual.png", img)
