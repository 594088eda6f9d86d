"""The web viewer's figures for docs/viewer.md: page weight, time to first frame, and the
silhouette IoU of hash poses against ``headforge pose`` + ``headforge show`` (same camera).

Usage: .venv/bin/python bench/measure_viewer.py [MODEL] [--loads 3]
(needs chromium and the playwright package; MODEL defaults to the generic head)
"""

from __future__ import annotations

import argparse
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]     # the project first: tests/pipeline is no package

POSES = ("open_jaw=1000", "open_jaw=500,raise_l_cornerlip=300", "head_yaw=20000", "expression=joy",
         "viseme=aa", "open_jaw=1000,head_pitch=-15000", "stretch_l_cornerlip=400,stretch_r_cornerlip=400")
# ``--poses A B``: measure only these
SIZE = 512


def main() -> None:
    import imageio.v3 as iio
    from playwright.sync_api import sync_playwright
    from typer.testing import CliRunner

    from headmodel.formats import vrml97
    from headmodel.generic import generic_dir
    from pipeline.cli import app
    from pipeline.model_dir import model_wrl
    from helpers.viewer_browser import CHROMIUM_ARGS, chromium_path

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", type=Path, default=generic_dir())
    ap.add_argument("--loads", type=int, default=3)
    ap.add_argument("--poses", nargs="*", default=list(POSES))
    args = ap.parse_args()
    runner = CliRunner()
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        r = runner.invoke(app, ["view", str(args.model), "-o", str(d / "page")])
        assert r.exit_code == 0, r.output
        sizes = {p.name: p.stat().st_size for p in (d / "page").iterdir()}
        print("page weight: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in sorted(sizes.items()))
              + f"; total {sum(sizes.values()) / 1e6:.2f} MB")
        url = (d / "page" / "index.html").as_uri()
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS)
            firsts, walls = [], []
            for _ in range(args.loads):
                page = b.new_page(viewport={"width": 1100, "height": 700})
                t = time.perf_counter()
                page.goto(url)
                page.wait_for_function("window.headforge && window.headforge.firstFrameMs !== null", timeout=120_000)
                walls.append(time.perf_counter() - t)
                firsts.append(page.evaluate("window.headforge.firstFrameMs"))
                page.close()
            print(f"time to first frame (page clock, SwiftShader, {args.loads} loads): median "
                  f"{statistics.median(firsts):.0f} ms, range {min(firsts):.0f}..{max(firsts):.0f} ms; "
                  f"goto to first frame {statistics.median(walls):.1f} s")
            from headmodel.render import render_arrays, scene_camera

            neutral = vrml97.read(model_wrl(args.model))

            # the control: the neutral page against each posed picture says how much a pose
            # moves the silhouette, i.e. how far below the measured IoU a page ignoring it lands
            for pose in [""] + args.poses:
                r = runner.invoke(app, ["pose", str(args.model), "--values", pose or "open_jaw=1000", "-o",
                                        str(d / "posed.wrl")])
                assert r.exit_code == 0, r.output
                r = runner.invoke(app, ["show", str(d / "posed.wrl"), "-o", str(d / "show.png"), "--size",
                                        str(SIZE), "--backend", "numpy"])
                assert r.exit_code == 0, r.output
                cam = scene_camera(vrml97.read(d / "posed.wrl"), "front", (SIZE, SIZE))
                page = b.new_page(viewport={"width": 1100, "height": 700})
                page.goto(url + "#" + pose)
                page.wait_for_function("window.headforge && window.headforge.firstFrameMs !== null", timeout=120_000)
                page.evaluate("window.headforge.ready")
                page.evaluate(f"window.headforge.setSize({SIZE}, {SIZE})")
                eye = cam.center * 1e-3
                page.evaluate("([e, t, u]) => window.headforge.setCamera(e, t, u)",
                              [eye.tolist(), (eye + cam.R[2]).tolist(), (-cam.R[1]).tolist()])
                page.evaluate("window.headforge.drawn()")
                drawn = iio.imread(io.BytesIO(page.locator("#view canvas").screenshot()))[..., :3]
                shown = iio.imread(d / "show.png")[..., :3]
                a, bb = (shown < 250).any(axis=2), (drawn < 250).any(axis=2)
                what = f"#{pose}" if pose else "control: neutral page vs pose open_jaw=1000"
                line = f"IoU {what}: {(a & bb).sum() / (a | bb).sum():.4f}"
                if pose:
                    # the Face alone on the pixels the pose moves in its outline (the test's second check)
                    posed = vrml97.read(d / "posed.wrl")
                    face = render_arrays(posed.world_points("Face"), posed.node("Face").triangles(), cam,
                                         backend="numpy")
                    still = render_arrays(neutral.world_points("Face"), neutral.node("Face").triangles(), cam,
                                          backend="numpy")
                    page.evaluate("window.headforge.only(['Face'])")
                    page.evaluate("window.headforge.drawn()")
                    mine = iio.imread(io.BytesIO(page.locator("#view canvas").screenshot()))[..., :3]
                    f, n, m = ((x < 250).any(axis=2) for x in (face, still, mine))
                    moved = f != n
                    line += f"; Face outline: {moved.sum()} px moved, page agrees on {(m[moved] == f[moved]).mean():.3f}"
                print(line)
                page.close()
            b.close()


if __name__ == "__main__":
    main()
