"""The figures of docs/export.md: file sizes, export times and replay errors of a model's exports.

Usage: .venv/bin/python bench/export_figures.py MODEL [--vectors 200] [--seed 20]

Exports MODEL as .glb (sparse / dense targets, an animated clip, --arkit) and .usda / .usdc /
.usdz through ``headforge export`` (wall time of the command, the process start included),
then replays N random FAP vectors (tests/export_cases.py) through the glb's targets and
drives (headmodel.formats.gltf_read) and through UsdSkel.BlendShapeQuery, against the float64
ADT evaluation ``headforge pose`` runs; the Khronos validator's counts when .node/ has it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from helpers.export_cases import random_values, shape_weight  # noqa: E402

from headmodel.adt_eval import compile_adt  # noqa: E402
from headmodel.formats import gltf_read  # noqa: E402
from pipeline.model_dir import load_model  # noqa: E402


def export(model: Path, out: Path, *args) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pipeline", "export", str(model), "-o", str(out), *map(str, args)],
                   check=True, capture_output=True)
    return time.perf_counter() - t


def validator(path: Path) -> str:
    if shutil.which("node") is None or not (ROOT / ".node" / "node_modules" / "gltf-validator").exists():
        return "n/a"
    p = subprocess.run(["node", str(ROOT / "tools" / "gltf_validate.js"), str(path)], capture_output=True, text=True)
    issues = json.loads(p.stdout)["issues"]
    return f"{issues['numErrors']} errors, {issues['numWarnings']} warnings"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", type=Path)
    ap.add_argument("--vectors", type=int, default=200)
    ap.add_argument("--seed", type=int, default=20)
    args = ap.parse_args()
    scene, adt, _, name = load_model(args.model)
    compiled = compile_adt(adt, scene, dtype=np.float64)
    rng = np.random.default_rng(args.seed)
    vectors = [random_values(adt, rng) for _ in range(args.vectors)]
    refs = [compiled.apply(scene, fv) for fv in vectors]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        script = d / "talk.txt"
        script.write_text("duration 4 s\njoy 0.8 from 0.5 s for 2 s\nblinks\nnod at 1 s\nturn 0.2 at 2.5 s\n"
                          "visemes from 0.3 s: PP 0.12 aa 0.2 ou 0.15 E 0.2 oh 0.2\n")
        rows = []
        for label, file, extra in (("glb, sparse where smaller", "a.glb", []),
                                   ("glb, dense targets", "b.glb", ["--sparse", "never"]),
                                   ("glb + 4 s clip at 25 fps (script)", "c.glb", ["--script", script]),
                                   ("glb + 52 ARKit targets", "d.glb", ["--arkit"]),
                                   ("usda", "e.usda", []), ("usdc", "f.usdc", []), ("usdz", "g.usdz", [])):
            seconds = export(args.model, d / file, *extra)
            rows.append([label, (d / file).stat().st_size / 1e6, seconds,
                         validator(d / file) if file.endswith(".glb") else ""])
        g = gltf_read.read(d / "a.glb")
        glb_err = max(float(np.abs(ref.world_points(m) - got.world_points(m)).max())
                      for ref, fv in zip(refs, vectors) for got in [g.pose(fv)] for m in scene.meshes())
        usd_err = usd_error(d / "e.usda", scene, refs, vectors)
    print(f"model {name}: {len(scene.meshes())} meshes, {scene.node('Face').n_points} Face points, "
          f"{len(adt.tables)} tables")
    print("| export | size MB | `headforge export` s | Khronos validator |")
    print("| --- | --- | --- | --- |")
    for label, mb, s, v in rows:
        print(f"| {label} | {mb:.2f} | {s:.1f} | {v} |")
    print(f"\n{args.vectors} random FAP vectors (seed {args.seed}), worst vertex error against the ADT: "
          f"glb targets + drives {glb_err * 1000:.2f} µm (every mesh, world), "
          f"USD BlendShapeQuery {usd_err * 1000:.2f} µm (displaced meshes, skeleton space)")


def usd_error(path: Path, scene, refs, vectors) -> float:
    from pxr import Usd, UsdSkel, Vt

    stage = Usd.Stage.Open(str(path))
    worst = 0.0
    for prim in stage.GetDefaultPrim().GetChildren():
        if not prim.HasAPI(UsdSkel.BindingAPI) or not UsdSkel.BindingAPI(prim).GetBlendShapesAttr().Get():
            continue
        q = UsdSkel.BlendShapeQuery(UsdSkel.BindingAPI(prim))
        customs = [q.GetBlendShape(i).GetPrim().GetCustomData() for i in range(q.GetNumBlendShapes())]
        indices, offsets = q.ComputeBlendShapePointIndices(), q.ComputeSubShapePointOffsets()
        rest = prim.GetAttribute("points").Get()
        name = prim.GetName()
        m = scene.world_matrix(name)
        for ref, fv in zip(refs, vectors):
            sub = q.ComputeSubShapeWeights(Vt.FloatArray([shape_weight(c, fv) for c in customs]))
            pts = Vt.Vec3fArray(rest)
            q.ComputeDeformedPoints(sub[0], sub[1], sub[2], indices, offsets, pts)
            want = ref.node(name).points @ m[:3, :3].T + m[:3, 3]
            worst = max(worst, float(np.abs(np.array(pts) - want).max()))
    return worst


if __name__ == "__main__":
    main()
