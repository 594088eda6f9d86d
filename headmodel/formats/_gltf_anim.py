"""A FAP stream as a glTF animation: morph weights and node TRS per frame, LINEAR."""

from __future__ import annotations

import numpy as np

from headmodel.blend_targets import MeshTargets, target_weights
from headmodel.formats._gltf_buffer import GlbBuffer
from headmodel.formats._gltf_scene import node_trs
from headmodel.scenegraph import Transform

_PATHS = ("translation", "rotation", "scale")


def continuous_quaternions(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions with signs flipped so neighbours lie in one hemisphere (a LINEAR
    slerp between frames then takes the short way)."""
    q = np.array(q, dtype=np.float64)
    for i in range(1, len(q)):
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    return q


def node_tracks(transforms: dict[str, Transform], fields_per_frame: list[dict]) -> dict[str, dict]:
    """DEF name -> {path: (N, k) values} for every Transform the ADT drives.

    fields_per_frame : per frame {name: {field: value}} (CompiledADT.transform_fields)
    """
    out: dict[str, dict] = {}
    for name, tr in transforms.items():
        rows = {p: [] for p in _PATHS}
        for fields in fields_per_frame:
            t = Transform(name, translation=tr.translation, rotation=tr.rotation, scale=tr.scale,
                          center=tr.center, scale_orientation=tr.scale_orientation)
            for field, value in fields.get(name, {}).items():
                setattr(t, field, np.asarray(value, dtype=np.float64))
            trs = node_trs(t)
            if "matrix" in trs:
                raise ValueError(f"Transform {name!r} has a non-uniform scale with its own orientation; "
                                 "glTF cannot animate it")
            rows["translation"].append(trs.get("translation", [0.0, 0.0, 0.0]))
            rows["rotation"].append(trs.get("rotation", [0.0, 0.0, 0.0, 1.0]))
            rows["scale"].append(trs.get("scale", [1.0, 1.0, 1.0]))
        tracks = {p: np.array(v, dtype=np.float64) for p, v in rows.items()}
        tracks["rotation"] = continuous_quaternions(tracks["rotation"])
        out[name] = {p: v for p, v in tracks.items() if not np.all(v == v[0]) or p == "rotation"}
    return out


def animation(buf: GlbBuffer, *, name: str, fps: float, n_frames: int, weights: dict[int, np.ndarray],
              tracks: dict[int, dict]) -> dict:
    """The glTF animation of N frames at ``fps``.

    weights : node index -> (N, n_targets) morph weights of the mesh that node holds
    tracks  : node index -> {'translation' | 'rotation' | 'scale': (N, 3 | 4)}
    """
    times = np.arange(n_frames, dtype=np.float64) / float(fps)
    time_acc = buf.accessor(times.astype(np.float32), min_max=True)
    samplers, channels = [], []

    def add(node: int, path: str, values: np.ndarray) -> None:
        samplers.append({"input": time_acc, "output": buf.accessor(values), "interpolation": "LINEAR"})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})

    for node, w in weights.items():
        if w.shape[1]:
            add(node, "weights", w.astype(np.float32).reshape(-1))
    for node, paths in tracks.items():
        for path, values in paths.items():
            add(node, path, values.astype(np.float32))
    return {"name": name, "samplers": samplers, "channels": channels}


def stream_weights(adt, targets: MeshTargets, stream) -> np.ndarray:
    """(N, n_targets) weights of a FAPStream's frames (NaN = 0, as the player reads them)."""
    return target_weights(adt, targets, np.nan_to_num(stream.values), stream.viseme[:, :3],
                          stream.expression[:, :4])
