"""What a front and a side photo leave of the face's far half, and which prior fills it best.

No photos are rendered and nothing is detected: each person's own Face (the generic topology,
so its grid nodes are known) is looked at by a front camera and a side one (1.3 m, a 50 mm
lens on a 2400 x 1600 frame, the side one on the person's +x), and its grid nodes are given
to the photo fit's deformation exactly as the fit would get them from perfect labels: a node
both cameras see as its 3-D point, a node one camera sees as its ray
(``fitting.photo.triangulate``).  The generic head, placed by a similarity on the person, is
deformed onto them (a) as the fit does by default before 25 Dec 2026, the far half's depth
the generic head's guess, and (b) with the mirror prior (``fitting.photo.symmetry``, weight
0.25): the far node's depth from its triangulated twin's reflection.  Errors: the deformed
Face's 'face' vertices to the person's Face surface (all, and the far half x < -10 mm).

Three populations: the project's synthetic people (``synth``: the generic head deformed, seeds
1-14), ICT-FaceKit identities (light-stage scans; the generic Face fitted to each, the
painter's guide of ``bench/photo_foreign_study.py``) and the real scan of
``real-scans/lee_perry_smith_head.obj`` (the generic Face fitted to it).

    PYTHONPATH=. .venv/bin/python bench/photo_far_half_study.py [--synth 1-14] [--ict 0-23] [--doc]

The ICT identities and the real scan need the corpora (HEADFORGE_CORPORA, tests/helpers/corpora.py);
~3 s a person, ~30 s more for each ICT identity not yet fitted (cached with the second renderer's).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "bench")]

import numpy as np  # noqa: E402

from _doc_sections import replace_subsection  # noqa: E402
from _seeds import seed_list  # noqa: E402
from fitting.photo.pose import grid_model  # noqa: E402
from fitting.photo.projection import visible  # noqa: E402
from fitting.photo.rounds import default_unlabelled, rim_mask  # noqa: E402
from fitting.photo.symmetry import mirror_nodes, mirror_targets  # noqa: E402
from fitting.photo.triangulate import deform, ray_constraints  # noqa: E402
from fitting.rigid import transform_points, umeyama  # noqa: E402
from headmodel.camera import Camera  # noqa: E402
from headmodel.generic import generic_regions, load_generic_head  # noqa: E402
from headmodel.geometry import vertex_normals  # noqa: E402
from headmodel.grid import generic_grid  # noqa: E402
from headmodel.surface_distance import point_to_surface  # noqa: E402

HEADING = "## The far half's depth"
SUBHEADING = "### Per person"
MIRROR_WEIGHT = 0.25
SINGLE_VIEW_WEIGHT = 0.5       # the fit's default (PhotoFitOptions.single_view_weight)


class _Generic:
    """The generic Face, its grid and what the fit may label."""

    def __init__(self):
        scene, self.fps = load_generic_head()
        self.scene = scene
        node = scene.node("Face")
        self.V0 = scene.world_points("Face")
        self.F = node.triangles().astype(np.int64)
        self.gm = grid_model(generic_grid(node, self.fps), len(self.V0))
        self.face = generic_regions()["face"]
        self.twin = mirror_nodes(self.V0, self.gm.nodes)
        self.vertex_twin = mirror_nodes(self.V0, np.arange(len(self.V0)))
        self.allowed = ~(default_unlabelled(self.F, len(self.V0)) | rim_mask(self.F, len(self.V0)))[self.gm.nodes]
        self.far = self.face & (self.V0[:, 0] < -10.0)


def _constraints(g: _Generic, T: np.ndarray, rest: np.ndarray, cams: dict):
    """The fit's node constraints from perfect labels: (node index (K,), target (K, 3), ray (K, 3))."""
    P, N = T[g.gm.nodes], vertex_normals(T, g.F)[g.gm.nodes]
    vis = {v: visible(cam, T, g.F, P, N, min_cos=0.15) & g.allowed for v, cam in cams.items()}
    both = vis["front"] & vis["side"]
    idx, tgt, ray = [np.flatnonzero(both)], [P[both]], [np.zeros((int(both.sum()), 3))]
    for v, cam in cams.items():
        k = np.flatnonzero(vis[v] & ~both)
        uv, _ = cam.project(P[k])
        p, d = ray_constraints(cam, uv, rest[g.gm.nodes[k]])
        idx.append(k)
        tgt.append(p)
        ray.append(d)
    return np.concatenate(idx), np.concatenate(tgt), np.concatenate(ray)


def person_row(g: _Generic, T: np.ndarray, name: str) -> dict:
    """Errors (median, p95 mm; face and far half) of both priors for the person's Face T (n, 3)."""
    M = umeyama(g.V0, T, with_scale=True)
    rest = transform_points(M, g.V0)
    R = M[:3, :3] / np.cbrt(np.linalg.det(M[:3, :3]))
    c = T[g.face].mean(axis=0)
    up = R @ [0.0, 1.0, 0.0]
    cams = {v: Camera.look_at(c + 1300.0 * (R @ axis), c, up, (2400, 1600), 27.0)
            for v, axis in (("front", [0.0, 0.0, 1.0]), ("side", [1.0, 0.0, 0.0]))}
    idx, tgt, ray = _constraints(g, T, rest, cams)
    w = np.where(np.abs(ray).sum(axis=1) > 0, SINGLE_VIEW_WEIGHT, 1.0)
    k_m, t_m = mirror_targets(idx, tgt, ray, g.twin, R @ [1.0, 0.0, 0.0])
    fits = {"generic": deform(rest, g.F, g.gm.nodes[idx], tgt, ray, w),
            "mirror": deform(rest, g.F, np.concatenate([g.gm.nodes[idx], g.gm.nodes[k_m]]), np.concatenate([tgt, t_m]),
                             np.concatenate([ray, np.zeros((len(k_m), 3))]),
                             np.concatenate([w, np.full(len(k_m), MIRROR_WEIGHT)]))}
    row = {"person": name, "triangulated": int((np.abs(ray).sum(axis=1) == 0).sum()), "single": int(len(idx)),
           "mirror_targets": int(len(k_m)), "asymmetry": _asymmetry(g, T)}
    row["single"] -= row["triangulated"]
    for prior, Vd in fits.items():
        for part, mask in (("face", g.face), ("far", g.far)):
            e = point_to_surface(Vd[mask], T, g.F)[0]
            row[f"{prior}_{part}"] = (float(np.median(e)), float(np.percentile(e, 95)))
    print(row, flush=True)
    return row


def _asymmetry(g: _Generic, T: np.ndarray) -> tuple:
    """(median, p95 mm) of the person's mirrored face (T (n, 3) reflected, then rigidly laid on T
    by its vertices' twins) to their face: how far their far half is from their near half's
    mirror image, across the surface."""
    twin = g.vertex_twin
    idx = np.flatnonzero(g.face)
    idx = idx[twin[idx] >= 0]
    mirrored = T * [-1.0, 1.0, 1.0]
    M = umeyama(mirrored[twin[idx]], T[idx], with_scale=False)
    d = point_to_surface(transform_points(M, mirrored)[twin[idx]], T, g.F)[0]
    return float(np.median(d)), float(np.percentile(d, 95))


def _synthetic(seeds):
    from headmodel.makehuman.generic import load_generic
    from headmodel.makehuman.identity import make_identity

    mh = load_generic()
    for s in seeds:
        # the identity stream of synth.subject's make_subject(seed=s)
        scene, _ = make_identity(np.random.default_rng(np.random.SeedSequence(s).spawn(5)[0]), mh)
        yield f"synthetic {s}", scene.world_points("Face")


def _ict(seeds):
    from helpers.corpora import corpora_root
    from helpers.foreign_subjects import ict_painted_head
    from helpers.ict_family import ICT_FILE, load_ict
    from _foreign_renders import HEADS

    ict = load_ict(corpora_root().joinpath(*ICT_FILE))
    for s in seeds:
        yield f"ICT {s}", ict_painted_head(ict, s, HEADS).face


def _real(g: _Generic):
    from fitting.scan.cleaning import load_scan
    from fitting.scan.fit_scan import fit_neutral_to_scan
    from helpers.corpora import corpora_root

    path = corpora_root() / "real-scans" / "lee_perry_smith_head.obj"
    fit = fit_neutral_to_scan(g.scene, g.fps, load_scan(path, "auto"), face_mask=g.face)
    yield "real scan (Lee Perry-Smith)", fit.scene.world_points("Face")


def _cell(t) -> str:
    return f"{t[0]:.2f} / {t[1]:.2f}"


def _span(x: list) -> str:
    return f"{min(x):.2f}" if len(x) == 1 else f"{min(x):.2f}-{max(x):.2f}"


def table(rows: list) -> str:
    lines = ["| person | asymmetry | nodes triangulated / one view / mirror targets | generic prior: face | far half | "
             "mirror prior: face | far half |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['person']} | {_cell(r['asymmetry'])} | "
                     f"{r['triangulated']} / {r['single']} / {r['mirror_targets']} | "
                     f"{_cell(r['generic_face'])} | {_cell(r['generic_far'])} | {_cell(r['mirror_face'])} | "
                     f"{_cell(r['mirror_far'])} |")
    groups = {}
    for r in rows:
        groups.setdefault(r["person"].split(" ")[0], []).append(r)
    lines.append("")
    for name, rs in groups.items():
        better = sum(r["mirror_face"][1] < r["generic_face"][1] for r in rs)
        gp = [r["generic_face"][1] for r in rs]
        mp = [r["mirror_face"][1] for r in rs]
        asym = [r["asymmetry"][0] for r in rs]
        lines.append(f"- {name} ({len(rs)}): asymmetry {_span(asym)} mm median; face p95 with the generic prior "
                     f"{_span(gp)} mm, with the mirror {_span(mp)} mm; the mirror lower on {better} of {len(rs)}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--synth", default="1-14")
    ap.add_argument("--ict", default="0-23", help="ICT identities ('' for none)")
    ap.add_argument("--no-real", action="store_true", help="leave the real scan out")
    ap.add_argument("--doc", action="store_true",
                    help=f"replace the subsection {SUBHEADING!r} of {HEADING!r} in docs/photo_study.md")
    a = ap.parse_args(argv)
    g = _Generic()
    people = list(_synthetic(seed_list(a.synth))) if a.synth else []
    people += list(_ict(seed_list(a.ict))) if a.ict else []
    people += [] if a.no_real else list(_real(g))
    rows = [person_row(g, T, name) for name, T in people]
    text = table(rows)
    print(text)
    if a.doc:
        replace_subsection(ROOT / "docs" / "photo_study.md", HEADING, SUBHEADING,
                           "\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_far_half_study.py` "
                           "(see its docstring; "
                           f"median / p95 mm; asymmetry: the mirrored face's distance to the face).\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
