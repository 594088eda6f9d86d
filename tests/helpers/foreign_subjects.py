"""Photo subjects from the second renderer (helpers.foreign_render): an ICT-FaceKit identity
with the generic grid painted on, photographed front and side, written as a subject folder
the product reads (photos/, subject.toml with the board; no cameras.json: the board
calibrates), and the fit's error against the identity's own surface (issue 18).

    head = ict_painted_head(ict, seed, cache)       # the scan fit that places the paint: ~30 s
    subject, truth = write_foreign_subject(out, head, seed, look)
    errors = foreign_errors(result, truth)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

from _synthetic_scan import range_scan  # noqa: E402
from fitting.rigid import transform_points  # noqa: E402
from fitting.scan.cleaning import ScanCloud  # noqa: E402
from fitting.scan.fit_scan import fit_neutral_to_scan  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from headmodel.grid import generic_grid  # noqa: E402
from headmodel.surface_distance import point_to_surface  # noqa: E402

from helpers.foreign_render import encode, render_view  # noqa: E402
from helpers.foreign_scene import ForeignHead, ForeignLook, foreign_scene, painted_head  # noqa: E402
from helpers.ict_family import ict_identity  # noqa: E402

__all__ = ["BOARD", "ict_painted_head", "write_foreign_subject", "foreign_errors"]

BOARD = {"squares_x": 7, "squares_y": 5, "square_mm": 30.0, "marker_mm": 22.0, "dictionary": "DICT_5X5_100"}


def ict_painted_head(ict: dict, seed: int, cache: Path | None = None) -> ForeignHead:
    """ICT identity ``seed`` with the generic grid painted where the scan fit puts it."""
    path = None if cache is None else Path(cache) / f"ict_painted_{seed}.npz"
    if path is not None and path.exists():
        with np.load(path) as z:
            if "face" in z.files:
                return ForeignHead(z["V"], z["F"], z["grid"], z["face"])
    rng = np.random.default_rng([seed, 18])
    head = ict_identity(ict, rng, names=[])
    P, N, pose, _ = range_scan(head.V, head.F, n_points=150_000, noise_mm=0.0, pose_deg=(0.0, 0.0, 0.0), seed=seed)
    generic, fps = load_generic_head()
    fit = fit_neutral_to_scan(generic, fps, ScanCloud(P, N), face_mask=generic_regions()["face"])
    to_ict = np.linalg.inv(fit.scan_to_model @ pose)
    face = transform_points(to_ict, fit.scene.world_points("Face"))
    edges = generic_grid(generic.node("Face"), fps)
    out = painted_head(head.V, head.F, face, edges, rng)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, V=out.V, F=out.F, grid=out.grid, face=out.face)
    return out


def write_foreign_subject(out: Path, head: ForeignHead, seed: int, look: ForeignLook) -> tuple[Path, dict]:
    """SUBJECT folder under ``out`` with the two photos; truth: board_to_world (4, 4), V, F,
    the cameras and what was drawn."""
    rng = np.random.default_rng([seed, 1818])
    scene = foreign_scene(head, BOARD, rng, look)
    subject = Path(out)
    (subject / "photos").mkdir(parents=True, exist_ok=True)
    names = {}
    for view in ("front", "side"):
        img = render_view(scene, view, look, seed)
        data, ext = encode(img, look, rng)
        names[view] = f"photos/{view}.{ext}"
        (subject / names[view]).write_bytes(data)
    board = ", ".join(f"{k} = {json.dumps(v) if isinstance(v, str) else f'{v:g}'}" for k, v in BOARD.items())
    (subject / "subject.toml").write_text(
        f'name = "{subject.name}"\nunits = "m"\n\n[neutral]\n'
        f'photos = {{ front = "{names["front"]}", side = "{names["side"]}" }}\nboard = {{ {board} }}\n')
    # the truth surface: the skin and the eyeballs behind its eye holes (the generic head's
    # eyelids close over an eye the skin alone has a hole at)
    parts = [m for m in scene.meshes if m.material in ("skin", "eye")]
    offsets = np.cumsum([0] + [len(m.V) for m in parts])
    V = np.vstack([m.V for m in parts])
    F = np.vstack([m.F + o for m, o in zip(parts, offsets)])
    truth = {"board_to_world": scene.board_to_world, "V": V, "F": F,
             "cameras": scene.cameras, "light": scene.light, "info": scene.info}
    return subject, truth


def foreign_errors(res, truth: dict) -> dict:
    """Face-region fit -> truth surface distances (mm) of a PhotoFitResult: the fitted Face
    in the board frame, mapped by the true board pose, against the identity's skin."""
    G = truth["board_to_world"] @ np.linalg.inv(res.board_to_model)
    Vf = res.scene.world_points("Face") @ G[:3, :3].T + G[:3, 3]
    d = point_to_surface(Vf[generic_regions()["face"]], truth["V"], truth["F"])[0]
    return {"face_fit_to_truth_mm_median": float(np.median(d)), "face_fit_to_truth_mm_p95": float(np.percentile(d, 95))}
