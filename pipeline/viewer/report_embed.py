"""The viewer inside a build's ``report.html``: the model folder gets ``viewer/`` and the
report an iframe of it (and a link to open it whole)."""

from __future__ import annotations

from pathlib import Path

from headmodel.feature_points import read_feature_points
from headmodel.formats.gltf import build_glb
from pipeline.viewer.page import viewer_meta, write_viewer

__all__ = ["VIEWER_DIR", "report_viewer"]

VIEWER_DIR = "viewer"


def report_viewer(out: Path, name: str, scene, adt, *, base_dir=None) -> str:
    """Write ``out/viewer/`` for the model (scene, adt) and return the report's HTML section;
    '' (and no folder) when the model cannot be exported to glTF."""
    out = Path(out)
    try:
        glb = build_glb(scene, adt, base_dir=base_dir if base_dir is not None else out)
    except ValueError:
        return ""
    fp = out / "feature_points.json"
    points = read_feature_points(fp) if fp.is_file() else {}
    write_viewer(out / VIEWER_DIR, name, glb, viewer_meta(scene, points))
    page = f"{VIEWER_DIR}/index.html"
    return (f"<h2>Viewer</h2><p>Sliders for every FAP, visemes, expressions and .fap playback "
            f"(<a href='{page}'>open it on its own page</a>; <code>{page}#open_jaw=1000</code> poses it).</p>"
            f"<iframe src='{page}' title='HeadForge viewer' style='width:100%;height:640px;border:1px solid #ccc'>"
            f"</iframe>")
