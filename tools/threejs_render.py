"""A HeadForge .glb drawn by a third-party renderer: three.js (GLTFLoader) in headless Chromium.

Usage: .venv/bin/python tools/threejs_render.py HEAD.glb -o out.png [--pose 3:700,12:300] [--size 512]

Needs ``chromium`` (Debian) and ``three`` and ``puppeteer-core`` from npm
(``npm install --prefix .node three puppeteer-core``).  The
page (tools/threejs_render/index.html) poses the model from the file's extras alone, the
way a web player would: morph weights from extras.headforge.targets, node drives from the
nodes' extras.  It is served from 127.0.0.1 for the duration of the screenshot only.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("glb", type=Path)
    ap.add_argument("-o", "--output", type=Path, required=True)
    ap.add_argument("--pose", default="", help="FAP:value,... (low-level FAPs by number)")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--node-dir", type=Path, default=ROOT / ".node",
                    help="folder whose node_modules holds three and puppeteer-core")
    args = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None or not (args.node_dir / 'node_modules' / 'three').is_dir():
        raise SystemExit("needs chromium (apt-get install chromium) and three + puppeteer-core "
                         "(npm install --prefix .node three puppeteer-core)")
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        shutil.copy(ROOT / "tools" / "threejs_render" / "index.html", d / "index.html")
        shutil.copy(args.glb, d / "head.glb")
        (d / "three").symlink_to((args.node_dir / 'node_modules' / 'three').resolve())
        handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(d))
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        url = f"http://127.0.0.1:{server.server_port}/index.html?glb=head.glb&size={args.size}&pose={args.pose}"
        try:
            env = {**__import__("os").environ, "PUPPETEER_DIR": str(args.node_dir), "CHROMIUM": chromium}
            p = subprocess.run(["node", str(ROOT / "tools" / "threejs_render" / "shot.js"), url,
                                str(args.output.resolve()), str(args.size)],
                               capture_output=True, text=True, timeout=300, env=env)
            if p.returncode:
                raise SystemExit(f"three.js render failed: {p.stderr.strip()[-500:]}")
        finally:
            server.shutdown()
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
