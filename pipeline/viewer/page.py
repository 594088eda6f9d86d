"""The viewer folder: index.html, the bundled page script, the model as base64, the streams.

``DIR/index.html`` opens from file:// with no server: Chromium blocks ES modules and fetch()
from file://, so the page is classic scripts only — ``headforge-viewer.js`` (three.js and the
page, one esbuild bundle, package data in ``static/``, rebuilt by ``make viewer-bundle``),
``model.js`` (``window.HEADFORGE_MODEL``: the glb of :mod:`headmodel.formats.gltf` as base64,
the FAP table, feature points) and ``streams.js`` (``window.HEADFORGE_STREAMS``: each .fap
stream written beside the page, by file name, so ``#fap=talk.fap`` plays it from file:// too).
"""

from __future__ import annotations

import base64
import json
import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from headmodel.atomic import atomic_dir
from headmodel.faps import EXPRESSIONS, VISEMES, fap_table

__all__ = ["ViewerOptions", "viewer_meta", "write_viewer", "THREE_VERSION", "PAGE_FILES"]

THREE_VERSION = "0.187.0"      # the pinned three.js of the bundle (Makefile: viewer-bundle)
PAGE_FILES = ("index.html", "headforge-viewer.js", "model.js", "streams.js", "THREE_LICENSE")


@dataclass(frozen=True)
class ViewerOptions:
    """streams : ((file name, .fap bytes), ...) written beside the page as they are, and into
    streams.js as text (UTF-8, else latin-1: how headmodel.formats.fap reads them)."""

    streams: tuple = ()


def viewer_meta(scene, feature_points: dict | None = None) -> dict:
    """The page's model description: the 68 FAPs (number, name, unit, usable range), the viseme
    and expression names, and feature points as (node, point indices, weights), which the page
    moves with the morphs (a glb vertex k < n_points is the model's point k)."""
    faps = [{"n": f.number, "name": f.name, "unit": f.unit, "bidirectional": f.bidirectional,
             "min": f.range_min, "max": f.range_max, "desc": f.description} for f in fap_table()]
    points = []
    for label, fp in sorted((feature_points or {}).items()):
        if fp.vertex is not None:
            verts, w = [int(fp.vertex)], [1.0]
        else:
            tri = scene.node(fp.node).triangles()[fp.triangle]
            verts, w = [int(v) for v in tri], [float(b) for b in fp.bary]
        points.append({"label": label, "node": fp.node, "verts": verts, "w": w})
    return {"faps": faps, "aliases": {}, "visemes": list(VISEMES), "expressions": list(EXPRESSIONS),
            "featurePoints": points}


def _js_assign(name: str, value) -> str:
    # "</" cannot end a script element here, but the .js files are also pasted inline by
    # report pages; escaping it keeps both safe
    text = json.dumps(value, separators=(",", ":")).replace("</", "<\\/")
    return f"window.{name} = {text};\n"


def write_viewer(out: Path, name: str, glb: bytes, meta: dict, *, options: ViewerOptions = ViewerOptions()) -> dict:
    """Write the viewer folder ``out`` whole (a temporary folder renamed onto it).

    returns {file name: size in bytes} of what the page loads.
    """
    static = resources.files("pipeline.viewer").joinpath("static")
    page = static.joinpath("index.html").read_text().replace("__NAME__", _html(name)).replace(
        "__THREE__", THREE_VERSION)
    model = {"name": name, "glb": base64.b64encode(glb).decode("ascii"), "meta": meta}
    streams = {fname: _text(data) for fname, data in options.streams}
    with atomic_dir(out) as tmp:
        (tmp / "index.html").write_text(page, encoding="utf-8")
        (tmp / "model.js").write_text(_js_assign("HEADFORGE_MODEL", model), encoding="utf-8")
        (tmp / "streams.js").write_text(_js_assign("HEADFORGE_STREAMS", streams), encoding="utf-8")
        for f in ("headforge-viewer.js", "THREE_LICENSE"):
            with resources.as_file(static.joinpath(f)) as src:
                shutil.copyfile(src, tmp / f)
        for fname, data in options.streams:
            (tmp / fname).write_bytes(data)
        sizes = {p.name: p.stat().st_size for p in sorted(tmp.iterdir())}
    return sizes


def _text(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
