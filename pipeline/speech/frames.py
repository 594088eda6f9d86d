"""Rendering a stream's frames on several threads, in order.

The numpy renderer spends its time in large array operations that release the GIL, so
one Player per thread (each its own working copy of the scene) draws frames side by side;
frames come back in stream order with at most ``2 * jobs`` in flight.  open3d draws from
one GL context, so it renders on the calling thread.  With numpy the polygons the camera
cannot see while the head turns as far as the stream turns it are left out
(:mod:`pipeline.speech.culling`).
"""

from __future__ import annotations

import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from headmodel.faps import fap_number
from headmodel.render import resolve_backend
from pipeline.player import Player
from pipeline.pose_values import frame_values
from pipeline.speech.culling import culled_scene

__all__ = ["stream_frames", "max_head_angle"]

_HEAD = [fap_number(n) - 1 for n in ("head_pitch", "head_yaw", "head_roll")]


def max_head_angle(stream) -> float:
    """The largest head rotation of the stream, radians (AU = 1e-5 rad)."""
    v = np.nan_to_num(stream.values[:, _HEAD])
    return float(np.abs(v).max() * 1e-5) if v.size else 0.0


def stream_frames(scene, adt, stream, *, view: str = "front", size=(256, 256), backend: str = "auto",
                  base_dir=None, jobs: int = 1, cull: bool = True):
    """Yield (H, W, 3) uint8 frames 0..N-1 of ``stream`` on the model (scene, adt)."""
    first = Player(scene, adt, view, size, backend=backend, base_dir=base_dir)
    drawn_by = resolve_backend(backend, first.camera)
    if cull and drawn_by == "numpy":
        scene, _ = culled_scene(scene, adt, first.camera, max_head_rad=max_head_angle(stream),
                                base_dir=base_dir)
        first = Player(scene, adt, first.camera, backend="numpy", base_dir=base_dir)
    if jobs <= 1 or drawn_by != "numpy" or stream.n_frames < 2:
        for i in range(stream.n_frames):
            yield first.render(frame_values(stream, i))
        return
    players = [first] + [Player(scene, adt, first.camera, backend="numpy", base_dir=base_dir)
                         for _ in range(jobs - 1)]
    free = deque(players)
    lock = threading.Lock()

    def draw(i: int):
        with lock:
            player = free.popleft()
        try:
            return player.render(frame_values(stream, i))
        finally:
            with lock:
                free.append(player)

    with ThreadPoolExecutor(max_workers=jobs) as ex:
        pending = deque()
        for i in range(stream.n_frames):
            pending.append(ex.submit(draw, i))
            if len(pending) >= 2 * jobs:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
