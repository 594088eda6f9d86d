"""Writing the generic head's files into headmodel/data/generic_head/ (all atomically)."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_path, atomic_write_bytes, atomic_write_text
from headmodel.feature_points import fapu_from_points, feature_point_positions, write_feature_points

from .eyes import IRIS_UV, IRIS_UV_RADIUS
from .regions import ring_distance
from .texture import paint_skin, vertex_to_tex
from headmodel.formats import vrml97

__all__ = ["paint_weights", "write_all", "REGION_NAMES"]

REGION_NAMES = ("face", "lips", "eyelids", "ears", "scalp", "neck", "nose", "rigid")


def _polyline_distance(P, line):
    d = np.full(len(P), np.inf)
    t_best = np.zeros(len(P))
    total = np.r_[0, np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))]
    for i in range(len(line) - 1):
        a, b = line[i], line[i + 1]
        ab = b - a
        t = np.clip(((P - a) @ ab) / (ab @ ab), 0, 1)
        di = np.linalg.norm(P - (a + t[:, None] * ab), axis=1)
        better = di < d
        d[better] = di[better]
        t_best[better] = (total[i] + t[better] * np.linalg.norm(ab)) / total[-1]
    return d, t_best


def paint_weights(head, positions) -> dict[str, np.ndarray]:
    """Per-Face-vertex paint weights (V,) for the skin texture."""
    p, P = head.parts, head.parts.face.points
    n = len(P)
    k = next(i for i, r in enumerate(p.mouth_rings) if r == p.loops["vermilion"])
    d = ring_distance(n, p.face.faces, p.loops["contact"])
    lips = np.clip(k + 0.5 - d, 0, 1) * ~head.regions["interior"]
    brows = np.zeros(n)
    for a, m, b in (("4.1", "4.3", "4.5"), ("4.2", "4.4", "4.6")):
        line = np.array([positions[a], positions[m], positions[b]])
        dist, t = _polyline_distance(P, line)
        width = 6.0 - 2.5 * t                    # brows thin out towards the temple
        brows = np.maximum(brows, np.clip(1.5 - dist / width, 0, 1) * (1.0 - 0.3 * t))
    blush = np.zeros(n)
    for c in ("5.1", "5.2"):
        blush = np.maximum(blush, np.exp(-(np.linalg.norm(P - positions[c], axis=1) / 16.0) ** 2))
    return {"lips": lips, "brows": brows * ~head.regions["interior"], "blush": blush,
            "inside": head.regions["interior"].astype(float)}


def _png_bytes(img):
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", img, extension=".png", compress_level=9)


def write_all(head, scene, out: Path, mh: Path, provenance: dict) -> dict:
    """Write every file of the generic head into ``out``; returns the metadata written."""

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    p = head.parts
    vrml97.write(scene, out / "generic_head.wrl", digits=6)
    write_feature_points(out / "feature_points.json", head.points, extra={"positions": head.fixed})
    # measure on the scene as written (6 significant digits), as every reader will see it
    scene = vrml97.read(out / "generic_head.wrl")
    pos = feature_point_positions(scene, head.points)
    pos.update({k: np.asarray(v) for k, v in head.fixed.items()})
    fapu = fapu_from_points(pos)
    f = p.face
    w = paint_weights(head, pos)
    t2v = vertex_to_tex(f.faces, f.tex_faces, len(f.tex_points))
    from .parts import quad_tris

    img = paint_skin(f.tex_points, quad_tris(f.tex_faces), {k: v[t2v] for k, v in w.items()})
    atomic_write_bytes(out / "skin.png", _png_bytes(img))
    with atomic_path(out / "iris.png") as tmp:
        shutil.copyfile(Path(mh) / "eyes" / "materials" / "brown_eye.png", tmp)
    buf = io.BytesIO()
    mh_index = {"Face": f.base_index, "Hair": f.base_index[head.hair[2]],
                "UpperTeeth": p.helpers["UpperTeeth"].base_index,
                "LowerTeeth": p.helpers["LowerTeeth"].base_index, "Tongue": p.helpers["Tongue"].base_index,
                "LeftEye": np.full(len(p.eyes["left"].points), -1), "RightEye": np.full(len(p.eyes["right"].points), -1)}
    arrays = {k: head.regions[k] for k in REGION_NAMES}
    arrays.update({f"makehuman_index_{k}": v.astype(np.int64) for k, v in mh_index.items()})
    arrays["makehuman_to_model"] = p.M
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(out / "regions.npz", buf.getvalue())
    meshes = scene.meshes()
    meta = {
        "title": "HeadForge generic head",
        "units": "mm", "axes": "y up, face looks along +z, +x is the face's own left (MPEG-4)",
        "origin": "feature point 7.1 (top of the spine: MakeHuman joint-head) at (0, 0, 0); x = 0 is the symmetry plane",
        "makehuman_to_model": p.M.tolist(),
        "nodes": {k: {"vertices": int(m.n_points), "faces": int(m.n_faces)} for k, m in meshes.items()},
        "fapu_mm": fapu,
        "iris": {"uv_centre": {"LeftEye": list(IRIS_UV["left"]), "RightEye": list(IRIS_UV["right"])},
                 "uv_radius": IRIS_UV_RADIUS,
                 "radius_mm": {"LeftEye": p.eyes["left"].iris_radius, "RightEye": p.eyes["right"].iris_radius}},
        "eye_centres_mm": {"LeftEye": p.eyes["left"].centre.tolist(), "RightEye": p.eyes["right"].centre.tolist()},
        "jaw_pivot_mm": p.joints["mouth"].tolist(),
        "neutral": p.neutral,
        "neck_cut": "closed 42-vertex edge loop of the hm08 body, open boundary (not capped)",
        "regions": {k: int(v.sum()) for k, v in arrays.items() if k in REGION_NAMES},
        "provenance": provenance,
    }
    atomic_write_text(out / "generic_head.json", json.dumps(meta, indent=1) + "\n")
    for f in out.iterdir():        # atomic writes leave 0600; the data is for everyone to read
        if f.is_file():
            f.chmod(0o644)
    return meta
