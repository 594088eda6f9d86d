"""The grid detector's junctions against the true grid nodes, on both renderers (issue 18): those
the labelling's cover counts, the junctions along a line (a spur's branch point at several
spur lengths, ``fitting.photo.grid_detect.SPUR_WIDTHS``) left out.

    PYTHONPATH=. HEADFORGE_CORPORA=... .venv/bin/python bench/photo_spur_study.py \\
        --synth 1-14 --foreign 0-23 [--widths 0,0.5,1,1.5,2] [--renders DIR] [--doc]

A counted junction is *on a node* when it lies within 3 px of the true projection of a grid
node that the photo shows; a node is *found* when a counted junction lies that near it.  Truth: synthetic
subjects (synth.subject) paint the Face's edges exactly (helpers.photo_truth.visible_nodes);
the second renderer (tests/helpers/foreign_scene.py) paints the grid of a generic Face fitted
to an ICT-FaceKit identity onto its skin, so a node's true place is the skin point nearest
that fit's vertex (where the fit lies within 4 mm of the skin, as the painter draws), shown
when it faces the camera (cosine over 0.3) and is the first surface on its ray (hair, shirt
and board included).  The painter's wobble (0.6 mm) puts a painted crossing 1-3 px from that
point, inside the 3 px.  The second renderer's photos are kept under --renders
(bench/_foreign_renders.py) for the next run.  --doc writes the subsection "Junctions against
the true nodes" of docs/photo_study.md's "Spurs".
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]
from _doc_sections import replace_subsection  # noqa: E402
from _foreign_renders import HEADS, RENDERS, rendered  # noqa: E402
from _seeds import seed_list  # noqa: E402

NEAR_PX = 3.0


def foreign_truth(seed: int, renders: Path, ict: dict, gm):
    """(subject folder, {view: (true node pixels (N, 2), shown (N,) bool)}) of a second-renderer
    seed, rendered once into renders; ict the ICT-FaceKit corpus (helpers.ict_family.load_ict),
    gm the generic grid (fitting.photo.pose.GridModel)."""
    import cv2
    import open3d as o3d

    from helpers.foreign_scene import foreign_scene
    from helpers.foreign_subjects import BOARD, ict_painted_head
    from headmodel.geometry import face_normals
    from headmodel.surface_distance import point_to_surface
    from photo_foreign_study import look_for

    head = ict_painted_head(ict, seed, HEADS)
    look, _ = look_for(seed)
    subject, _ = rendered(seed, head, look, renders)
    scene = foreign_scene(head, BOARD, np.random.default_rng([seed, 1818]), look)
    d, P, tri, _ = point_to_surface(head.face[gm.nodes], head.V, head.F)
    n = face_normals(head.V, head.F)[tri]
    rs = o3d.t.geometry.RaycastingScene()
    for m in scene.meshes:
        rs.add_triangles(m.V.astype(np.float32), m.F.astype(np.uint32))
    out = {}
    for view, cam in scene.cameras.items():
        centre = -cam["R"].T @ cam["t"]
        ray = P - centre
        dist = np.linalg.norm(ray, axis=1)
        ray /= dist[:, None]
        facing = np.abs((n * ray).sum(axis=1)) > 0.3
        hit = rs.cast_rays(o3d.core.Tensor(np.c_[np.repeat(centre[None], len(P), 0), ray].astype(np.float32)))
        first = hit["t_hit"].numpy() > dist - 1.0
        uv, _ = cv2.projectPoints(P, cv2.Rodrigues(cam["R"])[0], cam["t"], cam["K"], cam["dist"])
        out[view] = (uv[:, 0], facing & first & (d < 4.0))
    return subject, out


def corpus_and_grid():
    """(the ICT-FaceKit corpus, the generic head's GridModel), read once for every seed."""
    from fitting.photo.pose import grid_model
    from headmodel.generic import load_generic_head
    from headmodel.grid import generic_grid
    from helpers.corpora import corpora_root
    from helpers.ict_family import ICT_FILE, load_ict

    generic, fps = load_generic_head()
    face = generic.node("Face")
    return load_ict(corpora_root().joinpath(*ICT_FILE)), grid_model(generic_grid(face, fps), len(face.points))


def _synth_truth(seed: int, tmp: Path):
    from helpers.photo_truth import load_truth, visible_nodes
    from synth.photos import PhotoSettings
    from synth.subject import SynthSettings, make_subject

    s = SynthSettings(keys=("open_jaw",), amplitudes=(1.0,), capture_scanner=None, neutral="photos",
                      export_formats=("obj",), photos=PhotoSettings())
    subject, _ = make_subject(tmp, f"synth_{seed:04d}", seed, s)
    truth = load_truth(subject)
    return subject, {v: visible_nodes(truth, v) for v in ("front", "side")}, truth["board"]


def _counts(subject: Path, board, nodes: dict, widths) -> list[dict]:
    """Per view and spur length: junctions, those on a node, nodes found, nodes shown."""
    import imageio.v3 as iio
    from scipy.spatial import cKDTree

    from fitting.photo import grid_detect
    from fitting.photo.fit_steps import read_photos

    imgs = {v: np.ascontiguousarray(iio.imread(next((subject / "photos").glob(f"{v}.*")))[..., :3])
            for v in ("front", "side")}
    cj = subject / "photos" / "cameras.json"
    rows, saved = [], grid_detect.SPUR_WIDTHS
    try:
        for w in widths:
            grid_detect.SPUR_WIDTHS = w
            _, _, dets, _ = read_photos(imgs, board, cj if cj.exists() else None, None, {})
            for v, (uv, shown) in nodes.items():
                J, U = dets[v].points[~dets[v].along_line], uv[shown]
                on = cKDTree(U).query(J)[0] < NEAR_PX if len(U) and len(J) else np.zeros(len(J), bool)
                found = cKDTree(J).query(U)[0] < NEAR_PX if len(J) and len(U) else np.zeros(len(U), bool)
                rows.append({"w": w, "view": v, "junctions": len(J), "on_node": int(on.sum()),
                             "found": int(found.sum()), "shown": int(len(U))})
    finally:
        grid_detect.SPUR_WIDTHS = saved
    return rows


def figure(subject: Path, nodes: dict, out: Path, box=(1000, 560, 1060, 620), scale: int = 6) -> None:
    """Two panels of one crop of the front photo of subject: the whole skeleton and its
    junctions (green: on a node, red: not; white rings: the true nodes), and the skeleton with
    its spurs cut, the junctions that takes away (along a line, not counted) in yellow."""
    import cv2
    import imageio.v3 as iio
    from scipy.spatial import cKDTree

    from fitting.photo import grid_detect

    img = np.ascontiguousarray(iio.imread(next((subject / "photos").glob("front.*")))[..., :3])
    uv, shown = nodes["front"]
    x0, y0, x1, y1 = box
    det = grid_detect.detect_grid(img)
    near = cKDTree(uv[shown]).query(det.points)[0] < NEAR_PX
    panels = []
    for title, sk, flag in (("the whole skeleton", det.skel, np.zeros(len(near), bool)),
                            (f"spurs cut at {grid_detect.SPUR_WIDTHS:g} line width", grid_detect.spurless(det.skel, det.mask),
                             det.along_line)):
        c = cv2.resize(img[y0:y1, x0:x1], None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        for x, y in zip(*np.nonzero(sk[y0:y1, x0:x1])[::-1]):
            cv2.rectangle(c, (x * scale + 2, y * scale + 2), (x * scale + scale - 3, y * scale + scale - 3), (255, 0, 255), -1)
        for p in uv[shown]:
            cv2.circle(c, tuple(np.round((p - (x0, y0) + 0.5) * scale).astype(int)), 2 * scale, (255, 255, 255), 2)
        for p, ok, along in zip(det.points, near, flag):
            colour = (255, 230, 0) if along else (0, 220, 0) if ok else (255, 0, 0)
            cv2.drawMarker(c, tuple(np.round((p - (x0, y0) + 0.5) * scale).astype(int)), colour, cv2.MARKER_CROSS,
                           3 * scale, 3)
        cv2.putText(c, title, (8, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 255, 255), 2)
        panels.append(c)
    iio.imwrite(out, np.hstack([panels[0], np.full((panels[0].shape[0], 8, 3), 255, np.uint8), panels[1]]))

def table(rows: list[dict], widths) -> str:
    out = ["| renderer | spur length (line widths) | junctions counted | on a node | share on a node, per photo min-max | "
           "nodes found of those shown |", "|---|---|---|---|---|---|"]
    for r in ("synthetic", "second"):
        for w in widths:
            sel = [x for x in rows if x["renderer"] == r and x["w"] == w]
            if not sel:
                continue
            j, on = sum(x["junctions"] for x in sel), sum(x["on_node"] for x in sel)
            f, s = sum(x["found"] for x in sel), sum(x["shown"] for x in sel)
            share = [x["on_node"] / max(x["junctions"], 1) for x in sel]
            out.append(f"| {r} ({len(sel) // 2} pairs) | {w:g} | {j} | {on} ({on / max(j, 1):.1%}) | "
                       f"{min(share):.2f}-{max(share):.2f} | {f} / {s} ({f / max(s, 1):.1%}) |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--synth", default="1-14")
    ap.add_argument("--foreign", default="0-23")
    ap.add_argument("--widths", default="0,0.5,1,1.5,2")
    ap.add_argument("--renders", type=Path, default=RENDERS)
    ap.add_argument("--doc", action="store_true")
    ap.add_argument("--figure", action="store_true", help="docs/photo_spurs.png from the second renderer's seed 0")
    a = ap.parse_args(argv)
    widths = [float(w) for w in a.widths.split(",")]
    from helpers.foreign_subjects import BOARD

    foreign = seed_list(a.foreign) if a.foreign else []
    ict, gm = corpus_and_grid() if foreign or a.figure else (None, None)
    if a.figure:
        figure(*foreign_truth(0, a.renders, ict, gm), ROOT / "docs" / "photo_spurs.png")
    rows = []
    for seed in seed_list(a.synth) if a.synth else []:
        with tempfile.TemporaryDirectory() as tmp:
            subject, nodes, board = _synth_truth(seed, Path(tmp))
            rows += [{"renderer": "synthetic", "seed": seed, **r} for r in _counts(subject, board, nodes, widths)]
        print(rows[-1], flush=True)
    for seed in foreign:
        subject, nodes = foreign_truth(seed, a.renders, ict, gm)
        rows += [{"renderer": "second", "seed": seed, **r} for r in _counts(subject, BOARD, nodes, widths)]
        print(rows[-1], flush=True)
    text = table(rows, widths)
    print(text)
    if a.doc:
        replace_subsection(ROOT / "docs" / "photo_study.md", "## Spurs", "### Junctions against the true nodes",
                           f"\n\nMade by `PYTHONPATH=. HEADFORGE_CORPORA=... .venv/bin/python bench/photo_spur_study.py "
                           f"--synth {a.synth} --foreign {a.foreign} --widths {a.widths} --doc` (see its docstring).\n\n"
                           f"{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
