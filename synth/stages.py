"""The stages of :func:`synth.subject.make_subject`, one function each.

Each writes its files under the subject folder ``root`` and returns what later stages need.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text
from headmodel.faps import fap_number
from headmodel.feature_points import feature_point_positions
from headmodel.formats import obj, vrml97
from headmodel.image_sampling import sample_bilinear, texture_pixels
from headmodel.makehuman.deform import apply_world_points
from headmodel.makehuman.expressions import build_expressions, capture_range, trajectory_points
from headmodel.makehuman.identity import make_identity
from headmodel.scene_parts import load_texture
from headmodel.temporal import random_temporal, temporal_text
from subject.manifest import Board, Capture, Photos, Subject, UNIT_MM, write_manifest
from synth.captures import capture_stem, dense_amplitudes, export_scene, expressions_npz, save_npz
from synth.files import GENERATOR_VERSION, write_image, write_json
from synth.grid import grid_edges
from synth.photos import cameras_json, make_photos
from synth.scan_output import write_scan
from synth.scanner import scan
from synth.truth import head_arrays, write_truth

__all__ = ["identity", "expressions", "neutral_scan", "photos", "captures", "truth", "manifest"]


def identity(rng, g):
    return make_identity(rng, g)


def expressions(truth_scene, g, info, keys):
    return build_expressions(truth_scene, g, info, names=list(keys))


def _fp_positions(scene, g) -> dict:
    return feature_point_positions(scene, g.feature_points)


def neutral_scan(root: Path, rng, scene, g, s, colors: np.ndarray):
    """Scan the truth neutral -> scan/neutral.ply (+ landmarks.json); returns the ScanResult.
    colors: (M, 3) the truth's vertex colours (:func:`_vertex_colors`)."""

    V, F, labels = head_arrays(scene)
    res = scan(V, F, s.scanner, seed=rng, labels=labels, vertex_colors=colors)
    write_scan(res, root / "scan" / "neutral.ply")
    if s.landmarks:
        from synth.files import write_json

        pos = _fp_positions(scene, g)
        write_json(root / "scan" / "landmarks.json",
              {k: (res.pose[:3, :3] @ p + res.pose[:3, 3]).tolist() for k, p in pos.items()})
    return res


def _vertex_colors(scene, base_dir) -> np.ndarray:
    """(M, 3) float colours in [0, 1] of every vertex in head_arrays order: textured meshes
    sampled at each vertex's texture coordinate, the others their material colour."""

    out = []
    for shape, _ in scene.shapes():
        ifs, app = shape.geometry, shape.appearance
        col = np.tile(np.asarray(app.diffuse_color if app else (0.8, 0.8, 0.8), dtype=np.float64), (ifs.n_points, 1))
        tex = load_texture(Path(base_dir or "."), app.texture_url) if app is not None and app.texture_url else None
        if tex is not None and ifs.tex_points is not None:
            first = np.zeros(ifs.n_points, np.int64)
            first[ifs.face_index] = ifs.tex_index if ifs.tex_index is not None else ifs.face_index
            col = sample_bilinear(tex[:, :, :3], *texture_pixels(ifs.tex_points[first], tex.shape)) / 255.0
        out.append(np.clip(col, 0.0, 1.0))
    return np.concatenate(out)


def photos(root: Path, rng, scene, g, s):
    """Front and side photos -> photos/; returns (PhotoSet, grid edges (G, 2), {view: path})."""

    face = scene.node(g.face)
    seed_v = g.feature_points.get("9.3")
    grid = grid_edges(face.face_sizes, face.face_index,
                      seed_vertex=seed_v.vertex if seed_v is not None and seed_v.vertex is not None else None)
    pos = _fp_positions(scene, g)
    chin = float(pos["2.1"][1]) if "2.1" in pos else None
    ph = make_photos(scene, grid, rng, s.photos, face=g.face, base_dir=g.base_dir, chin_y=chin)
    paths = {v: write_image(root / "photos" / v, img, s.photo_format, s.jpeg_quality)
             for v, img in ph.images.items()}
    write_json(root / "photos" / "cameras.json", cameras_json(ph.cameras, extrinsics=False, k1=s.photos.lens_k1))
    return ph, grid, paths


def _capture_values(key: str, s) -> list[float]:
    lo, hi = (0.0, 63.0) if ":" in key else capture_range(key)
    vals = [float(round(f * hi)) for f in s.amplitudes if hi > 0]
    if key in s.negative_keys and lo < 0:
        vals += [float(round(f * lo)) for f in s.negative_amplitudes]
    return sorted(set(v for v in vals if v != 0))


def captures(root: Path, rng, model, g, s, unit: str, colors: np.ndarray) -> list[dict]:
    """Every capture's exports and scan -> captures/; returns the entries of captures.json
    (with the dense-truth arrays under the private key '_npz').  colors: (M, 3) the truth
    neutral's vertex colours (:func:`_vertex_colors`)."""

    entries, npz = [], {}
    cap_dir = root / "captures"
    cap_dir.mkdir(parents=True, exist_ok=True)
    # the neutral the exports are made from, so a build measures their motion against it
    if "obj" in s.export_formats:
        obj.write(cap_dir / "neutral.obj", export_scene(model.scene, UNIT_MM[unit]), digits=s.export_digits)
    scanner = replace(s.capture_scanner, unit=unit) if s.capture_scanner is not None else None
    # a real expression scanner images the skin with every frame; the truth's texture is
    # sampled per vertex once and rides on the posed vertices, so the colour moves with the
    # skin (same topology in every pose)
    colors = colors if scanner is not None and scanner.colors else None
    for key in s.keys:
        values = _capture_values(key, s)
        lo, hi = (0.0, 63.0) if ":" in key else capture_range(key)
        amps = dense_amplitudes(lo, hi, values, s.dense)
        npz.update(expressions_npz(model, key, amps))
        for v in values:
            stem = capture_stem(key, v)
            scene = apply_world_points(model.scene, trajectory_points(model, key, v))
            ex = export_scene(scene, UNIT_MM[unit])
            kind, name = (key.split(":", 1) if ":" in key else ("fap", key))
            e = {"key": key, "kind": kind, "name": name, "value": v,
                 "amplitude_index": int(np.flatnonzero(np.isclose(amps, v))[0])}
            if "obj" in s.export_formats:
                obj.write(cap_dir / f"{stem}.obj", ex, digits=s.export_digits)
                e["export"] = f"captures/{stem}.obj"
            if "wrl" in s.export_formats:
                vrml97.write(ex, cap_dir / f"{stem}.wrl", digits=s.export_digits)
                e["export_wrl"] = f"captures/{stem}.wrl"
            e.setdefault("export", e.get("export_wrl"))
            if scanner is not None:
                V, F, labels = head_arrays(scene)
                res = scan(V, F, scanner, seed=rng, labels=labels,
                           vertex_colors=colors if colors is not None and len(colors) == len(V) else None)
                write_scan(res, cap_dir / f"{stem}_scan.ply")
                e.update({"scan": f"captures/{stem}_scan.ply", "scan_model_to_scan": res.pose.tolist(),
                          "scan_unit": res.unit, "scan_n_points": int(len(res.points))})
            entries.append(e)
    if entries:
        entries[0]["_npz"] = npz
    return entries


def truth(root: Path, scene, g, info, model, scan_res, photo_out, entries, seed: int, s) -> None:
    """truth/: TRUTH.md's files (truth.write_truth) plus this generator's own."""

    tdir = root / "truth"
    write_truth(tdir, scene, feature_points=g.feature_points, scan=scan_res, scan_file="scan/neutral.ply",
                settings=s.scanner, seed=seed)
    npz = entries[0].pop("_npz") if entries and "_npz" in entries[0] else {}
    save_npz(tdir / "expressions.npz", npz)
    write_json(tdir / "captures.json", {"units": "mm (displacements); exports and scans in the subject unit",
                                   "captures": entries})
    settings = asdict(s)
    write_json(tdir / "subject.json", {"generator_version": GENERATOR_VERSION, "seed": seed,
                                  "fapu_mm": model.fapu, "identity": info, "settings": settings})
    if photo_out is not None:
        ph, grid, _ = photo_out
        cams = cameras_json(ph.cameras, ph.board_pose, k1=s.photos.lens_k1)
        cams["board"] = asdict(s.photos.board)
        cams["appearance"] = ph.info
        write_json(tdir / "cameras.json", cams)
        from synth.grid import grid_nodes

        save_npz(tdir / "grid.npz", {"edges": grid, "nodes": grid_nodes(grid, scene.node(g.face).n_points)})


def manifest(root: Path, name: str, s, unit: str, photo_out, entries) -> None:
    photos = board = cams = None
    if photo_out is not None:
        paths = photo_out[2]
        photos = Photos(paths["front"], paths["side"])
        board = s.photos.board if isinstance(s.photos.board, Board) else Board(**s.photos.board)
        cams = root / "photos" / "cameras.json"
    use_photos = s.neutral == "photos" and photos is not None
    caps = tuple(Capture(root / (e["scan"] if s.capture_files == "scan" and "scan" in e else e["export"]),
                         e["kind"], _fap_no(e), e["name"], e["value"]) for e in entries)

    # each synthetic person gets a timing of their own, so one script plays differently
    trng = np.random.default_rng([ord(c) for c in name])
    atomic_write_text(root / "temporal.adt", temporal_text(random_temporal(trng)))
    subj = Subject(root=root, name=name, units=unit, temporal=root / "temporal.adt",
                   neutral_scan=None if use_photos else root / "scan" / "neutral.ply",
                   neutral_photos=photos if use_photos else None,
                   board=board if use_photos else None, cameras=cams if use_photos else None,
                   landmarks=root / "scan" / "landmarks.json" if s.landmarks and not use_photos else None,
                   captures=caps,
                   neutral_export=root / "captures" / "neutral.obj" if "obj" in s.export_formats else None)
    write_manifest(subj, root / "subject.toml")


def _fap_no(e: dict) -> int:
    return {"expression": 2, "viseme": 1}.get(e["kind"]) or fap_number(e["name"])
