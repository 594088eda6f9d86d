"""Pictures of the synthetic-subject generator for docs/.

    python tools/make_synth_docs.py [-o docs] [--seed 0]

- ``synth_identities.png``: four identities (seeds S..S+3), front and three-quarter views;
- ``synth_expression_<key>.png``: one subject at 0 and at each capture amplitude of open_jaw
  (side view: the chin's arc) and of raise_l_cornerlip (front: the accelerating smile);
- ``synth_photos.png``: the front and side photos of subject S, downscaled.

Uses the numpy renderer, so the pictures are the same on every machine.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _render(scene, view: str, size=(360, 420), camera=None):
    from headmodel.render import render_scene
    from headmodel.makehuman.generic import load_generic

    return render_scene(scene, camera or view, size=size, backend="numpy", base_dir=load_generic().base_dir)


def _fixed_camera(scene, view: str, size):
    from headmodel.render import scene_camera

    return scene_camera(scene, view, size)


def identities(out: Path, seed: int, g) -> Path:
    from headmodel.render import contact_sheet, save_png
    from headmodel.makehuman.identity import make_identity

    tiles, labels = [], []
    for k in range(4):
        truth, info = make_identity(np.random.default_rng(np.random.SeedSequence(seed + k).spawn(5)[0]), g)
        for view in ("front", "three_quarter"):
            tiles.append(_render(truth, view))
        labels += [f"seed {seed + k}: {len(info['sliders'])} sliders, height x{info['scale'][1]:.3f}", ""]
    path = out / "synth_identities.png"
    save_png(path, contact_sheet(tiles, labels, cols=4))
    return path


def expression(out: Path, seed: int, g, key: str, view: str) -> Path:
    from headmodel.render import contact_sheet, save_png
    from headmodel.makehuman.expressions import build_expressions, capture_range, trajectory
    from headmodel.makehuman.identity import make_identity
    from synth.subject import SynthSettings

    truth, info = make_identity(np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[0]), g)
    model = build_expressions(truth, g, info, names=[key])
    hi = capture_range(key)[1]
    amps = [0.0] + [round(f * hi) for f in SynthSettings().amplitudes]
    cam = _fixed_camera(trajectory(model, key, amps[-1]), view, (360, 420))
    tiles = [_render(trajectory(model, key, a), view, camera=cam) for a in amps]
    path = out / f"synth_expression_{key}.png"
    save_png(path, contact_sheet(tiles, [f"{key} = {a:g}" for a in amps], cols=len(amps)))
    return path


def photos(out: Path, seed: int, g) -> Path:
    import cv2

    from headmodel.render import contact_sheet, save_png
    from synth.grid import grid_edges
    from headmodel.makehuman.identity import make_identity
    from synth.photos import make_photos

    rngs = [np.random.default_rng(x) for x in np.random.SeedSequence(seed).spawn(5)]
    truth, _ = make_identity(rngs[0], g)
    face = truth.node(g.face)
    fp = g.feature_points.get("9.3")
    grid = grid_edges(face.face_sizes, face.face_index, seed_vertex=getattr(fp, "vertex", None))
    ph = make_photos(truth, grid, rngs[2], face=g.face, base_dir=g.base_dir)
    tiles = [cv2.resize(ph.images[v], (1000, 750), interpolation=cv2.INTER_AREA) for v in ("front", "side")]
    path = out / "synth_photos.png"
    save_png(path, contact_sheet(tiles, ["front photo (2000x1500)", "side photo"], cols=2))
    return path


def main(argv=None) -> int:
    from headmodel.makehuman.generic import load_generic

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=Path("docs"))
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    a.output.mkdir(parents=True, exist_ok=True)
    g = load_generic()
    for p in (identities(a.output, a.seed, g), expression(a.output, a.seed, g, "open_jaw", "side"),
              expression(a.output, a.seed, g, "raise_l_cornerlip", "front"), photos(a.output, a.seed, g)):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
