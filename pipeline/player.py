"""Playing FAP values on a model: compiled ADT + fixed camera -> frames -> mp4 or PNG folder.

The ADT is compiled once (:func:`headmodel.adt_eval.compile_adt`), so a frame costs a few
small dense products per animated IndexedFaceSet plus setting the few animated Transform fields on one
working copy of the scene; the renderer draws the deformed points as overrides.  The camera
is framed once on the neutral model, so the head does not jitter from frame to frame.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Iterable

import numpy as np

from headmodel.errors import InputError
from headmodel.temp_names import temp_prefix
import errno
from headmodel.adt_eval import compile_adt
from headmodel.atomic import atomic_dir, atomic_path
from headmodel.render import camera_preset, render_scene, scene_camera

__all__ = ["Player", "parse_size", "output_kind", "write_mp4", "write_png_dir", "FRAME_PATTERN"]

FRAME_PATTERN = "frame_{:05d}.png"
_FRAME_RE = re.compile(r"frame_\d{5,}\.png\Z")


class Player:
    """Renders FAPValues of one model from one camera.

    scene, adt : the neutral model (not modified)
    camera     : a Camera, or a preset view name framed on ``frame_on`` (a mesh DEF name:
                 the face for contact sheets) or on the whole neutral scene
    size       : (width, height) used with a preset view
    """

    def __init__(self, scene, adt, camera="front", size=(256, 256), *, backend="auto",
                 base_dir=None, frame_on: str | None = None):

        self.compiled = compile_adt(adt, scene)
        self.work = scene.copy()
        self._nodes = self.work.names()
        self.backend, self.base_dir = backend, base_dir
        if not isinstance(camera, str):
            self.camera = camera
        elif frame_on is not None and frame_on in self._nodes:
            pts = scene.world_points(frame_on)
            self.camera = camera_preset(camera, pts.min(axis=0), pts.max(axis=0), size)
        else:
            self.camera = scene_camera(scene, camera, size)

    def pose(self, values) -> dict[str, np.ndarray]:
        """Set the animated Transform fields of the working scene for ``values``; returns the
        deformed points {mesh DEF name: (V, 3) float64 local points}."""
        for name, fields in self.compiled.transform_fields(values).items():
            node = self._nodes[name]
            for field, v in fields.items():
                setattr(node, field, np.asarray(v, dtype=np.float64))
        return self.compiled.deform(values)

    def render(self, values) -> np.ndarray:
        """(H, W, 3) uint8 picture of the model posed by ``values``."""

        overrides = self.pose(values)
        return render_scene(self.work, self.camera, backend=self.backend, base_dir=self.base_dir,
                            overrides=overrides)


def parse_size(text: str) -> tuple[int, int]:
    """'256' -> (256, 256); '320x240' -> (320, 240); InputError otherwise (16..4096)."""
    m = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*", str(text))
    if not m:
        raise InputError(f"--size must be N or WxH in pixels, got {text!r}")
    w = int(m.group(1))
    h = int(m.group(2)) if m.group(2) else w
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InputError(f"--size must be between 16 and 4096 pixels per side, got {text!r}")
    return w, h


def output_kind(path: Path, raw: str) -> str:
    """'mp4' for a .mp4 target, 'png' for a folder (ends with '/', is a folder, or has no
    suffix); InputError for anything else or a file where a folder is wanted."""
    if path.suffix.lower() == ".mp4" and not raw.endswith(("/", os.sep)):
        if path.is_dir():
            raise InputError("is a folder; give a .mp4 file name", path=path)
        return "mp4"
    if raw.endswith(("/", os.sep)) or path.is_dir() or not path.suffix:
        if path.exists() and not path.is_dir():
            raise InputError("exists and is not a folder (PNG frames need a folder)", path=path)
        if path.is_dir() and any(not _FRAME_RE.match(p.name) for p in path.iterdir()):
            raise InputError("the folder holds files other than frame_NNNNN.png; refusing to "
                             "replace it", path=path)
        return "png"
    raise InputError("-o must be a .mp4 file or a folder for PNG frames", path=path)


def write_mp4(frames: Iterable[np.ndarray], path: Path, fps: float, *, audio: Path | None = None) -> int:
    """H.264 yuv420p mp4 of (H, W, 3) uint8 frames (even H, W), written atomically; with
    ``audio`` (a wav) muxed in as AAC.  Returns the number of frames written; OSError naming
    ``path`` when ffmpeg cannot write it (its own messages are silenced: the cause is said
    once, in ours)."""
    import imageio.v2 as imageio

    n = 0
    with atomic_path(path, suffix=".mp4") as tmp:
        # ffmpeg writes into a folder of its own: stopped while ffmpeg still starts (Ctrl-C,
        # SIGTERM), the command removes the folder, and an ffmpeg that opens its output only
        # then finds no folder to leave a file in (seen: a hidden .out.mp4 after Ctrl-C)
        work = None
        try:
            work = Path(tempfile.mkdtemp(prefix=temp_prefix(path), dir=path.parent))
            video = work / f"video{path.suffix or '.mp4'}"
            writer = imageio.get_writer(video, format="FFMPEG", mode="I", fps=float(fps), codec="libx264",
                                        pixelformat="yuv420p", macro_block_size=2,
                                        ffmpeg_log_level="quiet", output_params=["-crf", "18"],
                                        **({"audio_path": str(audio), "audio_codec": "aac"} if audio else {}))
            try:
                for img in frames:
                    writer.append_data(img)
                    n += 1
            finally:
                writer.close()
            os.replace(video, tmp)
        except (OSError, RuntimeError) as e:
            raise _ffmpeg_error(e, tmp) from None
        finally:
            if work is not None:
                _remove_folder(work)
    return n


def _remove_folder(folder: Path) -> None:
    """Remove ``folder`` and what is in it, again if a process still writing there refills it."""
    for _ in range(5):
        shutil.rmtree(folder, ignore_errors=True)
        if not folder.exists():
            return
        time.sleep(0.1)


def _ffmpeg_error(e: Exception, tmp: Path) -> OSError:
    """What stopped ffmpeg writing ``tmp``: a full file system (what a broken pipe to ffmpeg
    almost always is), or ffmpeg's first line of complaint."""

    try:
        full = shutil.disk_usage(tmp.parent).free < 1 << 20
    except OSError:
        full = False
    if full:
        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp))
    first = (str(e).strip().splitlines() or [type(e).__name__])[0]
    return OSError(errno.EIO, f"ffmpeg could not write the video ({first})", str(tmp))


def write_png_dir(frames: Iterable[np.ndarray], path: Path) -> int:
    """frame_00000.png ... into a temporary folder beside ``path``, then swapped in for it
    (a previous frames folder is replaced whole).  Returns the number of frames written."""
    import imageio.v3 as iio

    n = 0
    with atomic_dir(path) as tmp:
        for img in frames:
            # encoded in memory, so a full disk fails in our write, not in imageio's finaliser
            (tmp / FRAME_PATTERN.format(n)).write_bytes(iio.imwrite("<bytes>", img, extension=".png"))
            n += 1
    return n
