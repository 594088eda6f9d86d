"""glTF 2.0 binary (.glb): the model with its ADT as morph targets, node rotations and clips.

Conventions are glTF's: metres, y up, the face looking along +z (the model's own axes, so
only the unit changes).  The scene graph is kept node for node (HeadX/HeadY/HeadZ, the eye
and jaw Transforms, one node per Shape named after it or its IndexedFaceSet: Face, Hair,
LeftEye, ...), textures are embedded.  A VRML Transform's centre is folded into the node's
translation (glTF has no pivot).

Every mesh an ADT table displaces gets one morph target per interval of every such table
(:mod:`headmodel.blend_targets`): the target is the displacement from the interval's start
border (nearer 0) to its end border, and a player reproduces the ADT with weight
``w = clamp((v - start) / (end - start), 0, 1)``, the outermost interval on each side not
clamped above.  The mesh's extras record it::

    "extras": {"targetNames": ["open_jaw[0,1080]", ...],
               "headforge": {"targets": [{"fap": 3, "start": 0, "end": 1080}, ...],
                             "fapu": {"ES0": 0.0692, ...}, "fapuUnit": "m",
                             "pointCount": 7000, "extraTargets": [...]}}

``targets`` is in target order; visemes and expressions carry ``"viseme": "aa"`` /
``"expression": "joy"`` in place of ``"fap"`` (borders over intensity 0..63).  Targets past
``len(targets)`` (``--arkit``) are described in ``extraTargets`` ({"name", "arkit", "faps"}).
``pointCount``: the model's points are the first vertices; extra vertices (texture seams)
name their point in the ``_POINT`` attribute.  Morph targets are sparse accessors where that
is smaller (indices + values < 12 bytes per vertex) and dense otherwise; base positions,
normals and animation data are always dense.

Transform tables become node rotations (translations, scales): the node's TRS is the
neutral pose; the node's extras say how the FAPs drive it::

    "extras": {"headforge": {"drives": [{"fap": 48, "field": "rotation", "axis": [1, 0, 0],
                                         "perUnit": 1e-05}, ...],
                             "vrml": {"translation": [..], "rotation": [ax, ay, az, angle],
                                      "center": [..], "scale": [..]}}}

(``perUnit``: radians, or metres for translations, per FAP unit; rotations compose in drive
order after the neutral rotation; the glTF translation is T + C - R.S.C.)

An optional FAP stream becomes one animation (morph weights and node TRS per frame at the
stream's fps, LINEAR).  :func:`read` loads a .glb back (:mod:`headmodel.formats.gltf_read`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.adt import ADT
from headmodel.adt_eval import compile_adt
from headmodel.atomic import atomic_write_bytes
from headmodel.blend_targets import ExtraTarget, MeshTargets, mesh_targets, target_key, transform_drives
from headmodel.fap_values import FAPValues
from headmodel.faps import FAPU_NAMES
from headmodel.formats import _gltf_anim
from headmodel.formats._gltf_buffer import ARRAY_BUFFER, GlbBuffer
from headmodel.formats._gltf_scene import MM, MeshLayout, SceneWriter
from headmodel.scenegraph import IndexedFaceSet, Scene, Transform

__all__ = ["GlbOptions", "ExtraTarget", "SPARSE_MODES", "build_glb", "write_glb"]

SPARSE_MODES = ("auto", "always", "never")


@dataclass(frozen=True)
class GlbOptions:
    """sparse : 'auto' (sparse where smaller) | 'always' | 'never' (players without sparse
    accessor support); extra_targets : ExtraTargets appended after the ADT's;
    animation_name : the clip's name."""

    sparse: str = "auto"
    extra_targets: tuple = ()
    animation_name: str = "fap"


def build_glb(scene: Scene, adt: ADT | None = None, *, base_dir=None, stream=None,
              options: GlbOptions = GlbOptions()) -> bytes:
    """The .glb bytes of ``scene`` (mm, MPEG-4 axes) with ``adt``'s morph targets and node
    drives, and ``stream`` (a FAPStream) as an animation.  ValueError on what glTF cannot say."""
    if options.sparse not in SPARSE_MODES:
        raise ValueError(f"sparse must be one of {SPARSE_MODES}, got {options.sparse!r}")
    if stream is not None and adt is None:
        raise ValueError("an animation needs the model's ADT")
    compiled = None
    if adt is not None:
        compiled = compile_adt(adt, scene, dtype=np.float64)
        scene = _neutral_transforms(scene, compiled)
    buf = GlbBuffer()
    w = SceneWriter(buf, Path(base_dir) if base_dir is not None else None)
    meshes = scene.meshes()
    targets = mesh_targets(adt, {k: v.n_points for k, v in meshes.items()}) if adt is not None else {}

    def add_mesh(ifs: IndexedFaceSet, layout: MeshLayout, material: int) -> int:
        prim = w.primitive(ifs, layout, material)
        mesh = {"name": ifs.name or f"mesh{len(w.meshes)}", "primitives": [prim]}
        _add_targets(buf, mesh, prim, ifs, layout, targets.get(ifs.name), adt, options)
        if layout.split and "extras" not in mesh:          # the reader's way back to the points
            mesh["extras"] = {"headforge": {"pointCount": ifs.n_points}}
        w.meshes.append(mesh)
        return len(w.meshes) - 1

    roots = [w.node(n, add_mesh) for n in scene.roots]
    if adt is not None:
        _add_drives(w, scene, adt)
    doc: dict = {"asset": {"version": "2.0", "generator": "HeadForge"}, "scene": 0,
                 "scenes": [{"name": scene.title or "HeadForge", "nodes": roots,
                             "extras": {"headforge": {"unit": "m", "up": "+y", "facing": "+z"}}}],
                 "nodes": w.nodes}
    for key in ("meshes", "materials", "textures", "images", "samplers"):
        if getattr(w, key):
            doc[key] = getattr(w, key)
    if stream is not None and stream.n_frames:
        doc["animations"] = [_stream_animation(buf, w, scene, adt, compiled, targets, stream, options)]
    return buf.glb(doc)


def write_glb(path, scene: Scene, adt: ADT | None = None, *, base_dir=None, stream=None,
              options: GlbOptions = GlbOptions()) -> int:
    """Write :func:`build_glb` atomically to ``path``; the file's size in bytes."""
    data = build_glb(scene, adt, base_dir=base_dir, stream=stream, options=options)
    atomic_write_bytes(path, data)
    return len(data)


def _neutral_transforms(scene: Scene, compiled) -> Scene:
    """A copy of ``scene`` with every driven Transform field at its ADT neutral value."""
    out = scene.copy()
    names = out.names()
    for node, fields in compiled.transform_fields(FAPValues()).items():
        for name, value in fields.items():
            setattr(names[node], name, value)
    return out


def _add_targets(buf: GlbBuffer, mesh: dict, prim: dict, ifs: IndexedFaceSet, layout: MeshLayout,
                 mt: MeshTargets | None, adt: ADT | None, options: GlbOptions) -> None:
    extra = [t for t in options.extra_targets if ifs.name in t.displacements]
    if mt is None and not extra:
        return
    pv = layout.point_of_vertex
    n_vertex = len(pv)
    idx_bytes = 2 if n_vertex <= 65535 else 4
    accessors, names = [], []

    def add(dense_points: np.ndarray) -> None:
        d = dense_points[pv] * MM
        rows = np.flatnonzero(np.any(d.astype(np.float32) != 0, axis=1))
        sparse = options.sparse == "always" or (
            options.sparse == "auto" and len(rows) * (idx_bytes + 12) < 12 * n_vertex)
        accessors.append(buf.sparse_accessor(n_vertex, rows, d[rows]) if sparse
                         else buf.accessor(d, target=ARRAY_BUFFER, min_max=True))

    records = []
    if mt is not None:
        for i, t in enumerate(mt.targets):
            add(mt.dense(i))
            names.append(t.label)
            records.append(t.key)
    for t in extra:
        add(np.asarray(t.displacements[ifs.name], dtype=np.float64).reshape(ifs.n_points, 3))
        names.append(t.name)
    prim["targets"] = [{"POSITION": a} for a in accessors]
    mesh["weights"] = [0.0] * len(accessors)
    hf: dict = {"targets": records}
    if adt is not None:
        hf["fapu"] = {u: float(adt.fapu[u]) * MM for u in FAPU_NAMES}
        hf["fapuUnit"] = "m"
    hf["pointCount"] = ifs.n_points
    if extra:
        hf["extraTargets"] = [{"name": t.name, **t.record} for t in extra]
    mesh["extras"] = {"targetNames": names, "headforge": hf}


def _add_drives(w: SceneWriter, scene: Scene, adt: ADT) -> None:
    by_node: dict[str, list] = {}
    for d in transform_drives(adt):
        t = adt.tables[d.table]
        rec = target_key(t.fap, t.name, 0, 0)
        rec.pop("start"), rec.pop("end")
        scale = 1.0 if d.field == "scale" else (MM if d.field == "translation" else 1.0)
        rec.update({"field": d.field, ("axis" if d.field == "rotation" else "direction"):
                    [float(x) for x in d.vector], "perUnit": float(d.per_unit * scale)})
        by_node.setdefault(d.node, []).append(rec)
    names = scene.names()
    for node, drives in by_node.items():
        tr = names[node]
        vrml = {"translation": [float(x) for x in tr.translation * MM],
                "rotation": [float(x) for x in tr.rotation], "center": [float(x) for x in tr.center * MM],
                "scale": [float(x) for x in tr.scale]}
        w.nodes[w.node_index[node]].setdefault("extras", {})["headforge"] = {"drives": drives, "vrml": vrml}


def _stream_animation(buf, w: SceneWriter, scene: Scene, adt: ADT, compiled, targets, stream,
                      options: GlbOptions) -> dict:
    weights = {}
    for mesh_name, node in w.mesh_node.items():
        n_extra = sum(1 for t in options.extra_targets if mesh_name in t.displacements)
        mt = targets.get(mesh_name)
        if mt is None and not n_extra:
            continue
        wt = _gltf_anim.stream_weights(adt, mt, stream) if mt is not None else np.zeros((stream.n_frames, 0))
        weights[node] = np.concatenate([wt, np.zeros((stream.n_frames, n_extra))], axis=1)
    names = scene.names()
    driven = {d.node: names[d.node] for d in transform_drives(adt)}
    driven = {k: v for k, v in driven.items() if isinstance(v, Transform)}
    fields = [compiled.transform_fields(FAPValues(low=np.nan_to_num(stream.values[i]),
                                                  viseme=stream.viseme[i, :3], expression=stream.expression[i, :4]))
              for i in range(stream.n_frames)]
    tracks = {w.node_index[k]: v for k, v in _gltf_anim.node_tracks(driven, fields).items()}
    return _gltf_anim.animation(buf, name=options.animation_name, fps=stream.fps, n_frames=stream.n_frames,
                                weights=weights, tracks=tracks)
