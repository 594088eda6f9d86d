"""open3d legacy ``Visualizer`` backend of :mod:`headmodel.render`, headless over EGL.

open3d 0.20's Filament ``OffscreenRenderer`` needs Vulkan and takes seconds per frame on
a CPU; the legacy Visualizer with ``create_window(visible=False)`` falls back to an EGL
offscreen context (Mesa llvmpipe) and draws a 20k-triangle head in a few hundredths of a
second.  One hidden window is kept per process and reused while the image size stays.
The camera goes in through ``convert_from_pinhole_camera_parameters(allow_arbitrary=True)``
with constant near/far planes, so it frames exactly like the numpy backend.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

import numpy as np
import json
from headmodel.geometry import vertex_normals
from pathlib import Path

__all__ = ["available", "probe_error", "render"]

_probe: dict[str, object] = {}
_window: dict[str, object] = {"vis": None, "size": None}


def available() -> bool:
    """True when open3d imports and makes an offscreen window (probed once, cached)."""
    if "ok" not in _probe:
        try:
            vis = _make_window(16, 16)
            vis.destroy_window()
            _probe["ok"], _probe["error"] = True, None
        except Exception as e:  # any failure (missing libEGL, libusb, driver) means "no"
            _probe["ok"], _probe["error"] = False, f"{type(e).__name__}: {e}"
    return bool(_probe["ok"])


def probe_error() -> str | None:
    """Why :func:`available` said no (None when it said yes or has not been asked)."""
    return _probe.get("error")  # type: ignore[return-value]


def _o3d():
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


def _make_window(width: int, height: int):
    o3d = _o3d()
    vis = o3d.visualization.Visualizer()
    # GLFW probes X11/Wayland first and libwayland prints "error: XDG_RUNTIME_DIR ..." on the
    # C stderr before open3d falls back to EGL; keep that noise unless creation fails.
    with _captured_stderr() as noise:
        ok = vis.create_window(width=width, height=height, visible=False)
    if not ok:
        raise RuntimeError("Visualizer.create_window(visible=False) failed (no EGL context)"
                           + (f": {noise.read().strip()}" if noise.read() else ""))
    return vis


class _Captured:
    text = ""

    def read(self) -> str:
        return self.text


@contextlib.contextmanager
def _captured_stderr():
    """Redirect file descriptor 2 (C-level stderr) to a temporary file while inside."""
    out = _Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.text = tmp.read().decode("utf-8", "replace")[-2000:]


def _visualizer(width: int, height: int):
    if _window["size"] != (width, height):
        if _window["vis"] is not None:
            _window["vis"].destroy_window()
            _window["vis"] = None
        _window["vis"] = _make_window(width, height)
        _window["size"] = (width, height)
        _set_lights(_window["vis"].get_render_option())
    return _window["vis"]


# The default rig has two full-power lights on the camera axis and washes a light-grey
# head out to white.  This one follows the numpy shader (headmodel.raster): a key light
# above-left of the camera, a weak fill on the axis, ambient; positions are in open3d's
# view frame (right, up, towards the eye) in bounding-box extents.
_LIGHTS = {
    "light0_position": [-0.7, 0.9, 2.0], "light0_diffuse_power": 0.62,
    "light0_specular_power": 0.12, "light0_specular_shininess": 24.0,
    "light1_position": [0.0, 0.0, 2.0], "light1_diffuse_power": 0.18,
    "light1_specular_power": 0.0,
    "light2_diffuse_power": 0.0, "light2_specular_power": 0.0,
    "light3_diffuse_power": 0.0, "light3_specular_power": 0.0,
    "light_ambient_color": [0.28, 0.28, 0.28],
}


def _set_lights(opt) -> None:
    """The light rig is only reachable through RenderOption's JSON form."""

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "render_option.json"
        opt.save_to_json(str(path))
        values = json.loads(path.read_text())
        values.update(_LIGHTS)
        path.write_text(json.dumps(values))
        opt.load_from_json(str(path))


def render(parts, camera, background: np.ndarray) -> np.ndarray:
    """Draw ``parts`` (list of scene_parts.Part) through ``camera``; returns (H, W, 3) uint8."""

    o3d = _o3d()
    vis = _visualizer(camera.width, camera.height)
    vis.clear_geometries()
    for p in parts:
        vis.add_geometry(_mesh(o3d, p, vertex_normals(p.V, p.F)), reset_bounding_box=True)
    opt = vis.get_render_option()
    opt.background_color = np.asarray(background, dtype=np.float64)
    opt.light_on = True
    opt.mesh_show_back_face = True     # heads are not consistently oriented, like numpy's
    opt.mesh_color_option = o3d.visualization.MeshColorOption.Color
    opt.mesh_shade_option = o3d.visualization.MeshShadeOption.Color   # = SmoothShade in C++
    vc = vis.get_view_control()
    vc.set_constant_z_near(float(camera.near))
    vc.set_constant_z_far(float(camera.far))
    params = o3d.camera.PinholeCameraParameters()
    params.intrinsic = o3d.camera.PinholeCameraIntrinsic(camera.width, camera.height, camera.K)
    params.extrinsic = camera.extrinsic
    if not vc.convert_from_pinhole_camera_parameters(params, allow_arbitrary=True):
        raise RuntimeError("open3d refused the camera parameters")
    buf = np.asarray(vis.capture_screen_float_buffer(do_render=True))
    return np.round(np.clip(buf, 0.0, 1.0) * 255.0).astype(np.uint8)


def _mesh(o3d, p, normals: np.ndarray):
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(p.V),
                                     o3d.utility.Vector3iVector(p.F.astype(np.int32)))
    mesh.vertex_normals = o3d.utility.Vector3dVector(normals)
    # without triangle normals the legacy shaders draw the mesh unlit
    mesh.compute_triangle_normals()
    mesh.vertex_colors = o3d.utility.Vector3dVector(p.albedo)
    if p.texture is not None:
        uv = p.corner_uv.reshape(-1, 2).copy()
        uv[:, 1] = 1.0 - uv[:, 1]      # open3d's v runs down the image, VRML's up
        mesh.triangle_uvs = o3d.utility.Vector2dVector(uv)
        mesh.textures = [o3d.geometry.Image(np.ascontiguousarray(p.texture))]
        mesh.triangle_material_ids = o3d.utility.IntVector(np.zeros(len(p.F), dtype=np.int32))
    return mesh
