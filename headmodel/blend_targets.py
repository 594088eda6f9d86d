"""ADT mesh tables as blend targets: one target per interval, weights that replay the ADT.

Engines blend a mesh as ``P + sum_i w_i T_i``.  An ADT mesh table is piecewise linear in its
FAP amplitude F, so one target per interval reproduces it exactly: the target of interval
[a, b] holds the displacement from its *start* border (the one nearer 0) to its *end* border,
``FAPU * (b - a) * D`` (D the table's motion per unit of |F| in that interval), and its weight
is ``w = clamp((F - start) / (end - start), 0, 1)``.  The outermost interval on each side of
0 is not clamped above, since the ADT extends its end intervals past the last border.  For
F >= 0 the weights of the negative intervals are 0 (and the other way round), so the sum is
the ADT's ``FAPU * sum_j len_j(F) D_j`` (headmodel.adt_eval).

Visemes and expressions are ordinary tables over intensity 0..63; the amplitude each table
gets from the FAP 1 / FAP 2 fields is :func:`headmodel.adt_eval.table_amplitudes`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel.adt import ADT
from headmodel.adt_eval import table_amplitudes

__all__ = ["BlendTarget", "ExtraTarget", "MeshTargets", "TransformDrive", "SideShape", "mesh_targets", "target_weights",
           "side_shapes", "side_weights",
           "transform_drives", "target_label", "target_key"]


@dataclass(frozen=True)
class BlendTarget:
    """One interval of one table on one mesh.

    table         : index of the table in ``adt.tables``
    start, end    : interval borders in FAP units, ``start`` the one nearer 0
    outer         : the outermost interval on its side (weight not clamped above 1)
    vertices      : (M,) int64 point indices the target moves (nonzero displacement)
    displacements : (M, 3) float64 displacement at weight 1, model units (mm)
    """

    table: int
    fap: int
    name: str
    start: int
    end: int
    outer: bool
    vertices: np.ndarray
    displacements: np.ndarray

    @property
    def label(self) -> str:
        return target_label(self.fap, self.name, self.start, self.end)

    @property
    def key(self) -> dict:
        return target_key(self.fap, self.name, self.start, self.end)


@dataclass(frozen=True)
class MeshTargets:
    """All targets of one IndexedFaceSet, in ADT table order then interval order (from 0 out,
    negative side first)."""

    node: str
    n_points: int
    targets: tuple[BlendTarget, ...]

    def dense(self, i: int) -> np.ndarray:
        """(n_points, 3) float64 displacement of target ``i``."""
        t = self.targets[i]
        out = np.zeros((self.n_points, 3))
        out[t.vertices] = t.displacements
        return out


@dataclass(frozen=True)
class TransformDrive:
    """One Transform-table of the ADT: ``field`` of ``node`` driven by a table.

    rotation   : axis (3,) unit; the angle grows by ``per_unit`` radians per FAP unit
    translation: direction (3,) times ``per_unit`` (FAPU) model units per FAP unit
    scale      : direction (3,), ``per_unit`` = 1 (scale has no FAPU)
    """

    table: int
    fap: int
    name: str
    node: str
    field: str
    vector: np.ndarray
    per_unit: float


@dataclass(frozen=True)
class ExtraTarget:
    """A blend target beyond the ADT's own (e.g. an ARKit blend shape, headmodel.arkit).

    displacements : {mesh DEF name: (V, 3) float64 displacement at weight 1, mm, local}
    record        : JSON-able description (glTF extras.headforge.extraTargets, USD customData)
    """

    name: str
    displacements: dict
    record: dict = field(default_factory=dict)


def target_label(fap: int, name: str, start: int, end: int) -> str:
    """``open_jaw[0,1080]``, ``viseme_aa[0,63]``, ``joy[0,63]``; negative side
    ``stretch_l_cornerlip[0,-1000]`` (start first)."""
    base = f"viseme_{name}" if fap == 1 else name
    return f"{base}[{start},{end}]"


def target_key(fap: int, name: str, start: int, end: int) -> dict:
    """The JSON record of a target: {"fap": 3, "start": 0, "end": 1080}, with "viseme" /
    "expression" in place of "fap" for FAP 1 / 2."""
    head = {"viseme": name} if fap == 1 else {"expression": name} if fap == 2 else {"fap": fap}
    return {**head, "start": int(start), "end": int(end)}


def mesh_targets(adt: ADT, n_points: dict[str, int]) -> dict[str, MeshTargets]:
    """IndexedFaceSet DEF name -> its MeshTargets, for every mesh some table displaces.

    n_points : {mesh name: point count}; tables on meshes not in it raise KeyError.
    """
    per_mesh: dict[str, list[BlendTarget]] = {}
    for ti, t in enumerate(adt.tables):
        fapu = adt.fapu_scale(t.fap)
        for m in t.meshes:
            if m.node not in n_points:
                raise KeyError(f"MIAP {t.fap} {t.name}: no mesh {m.node!r}")
            b = m.borders
            k = m.n_intervals
            zero = int(np.flatnonzero(b == 0)[0])
            # negative side from 0 outwards, then the positive side from 0 outwards
            order = list(range(zero - 1, -1, -1)) + list(range(zero, k))
            for j in order:
                lo, hi = int(b[j]), int(b[j + 1])
                negative = hi <= 0
                start, end = (hi, lo) if negative else (lo, hi)
                outer = j == 0 if negative else j == k - 1
                d = fapu * (hi - lo) * m.displacements[:, j, :]
                keep = np.any(d != 0.0, axis=1)
                per_mesh.setdefault(m.node, []).append(BlendTarget(
                    ti, t.fap, t.name, start, end, outer, m.vertices[keep].copy(), d[keep]))
    return {name: MeshTargets(name, int(n_points[name]), tuple(ts)) for name, ts in per_mesh.items()}


def target_weights(adt: ADT, targets: MeshTargets, low: np.ndarray, viseme: np.ndarray | None = None,
                   expression: np.ndarray | None = None) -> np.ndarray:
    """(N, n_targets) float64 weights that replay the ADT for N frames.

    low : (N, 68) low-level amplitudes (FAPStream.values layout, NaN = 0);
    viseme : (N, >=3) select1, select2, blend; expression : (N, >=4) s1, i1, s2, i2.
    """
    low = np.asarray(low, dtype=np.float64).reshape(-1, 68)
    n = len(low)
    vis = np.zeros((n, 3)) if viseme is None else np.asarray(viseme, dtype=np.float64).reshape(n, -1)[:, :3]
    exp = np.zeros((n, 4)) if expression is None else np.asarray(expression, dtype=np.float64).reshape(n, -1)[:, :4]
    amp = table_amplitudes(adt.tables, low, vis, exp)
    if not targets.targets:
        return np.zeros((n, 0))
    tab = np.array([t.table for t in targets.targets])
    start = np.array([t.start for t in targets.targets], dtype=np.float64)
    end = np.array([t.end for t in targets.targets], dtype=np.float64)
    cap = np.array([np.inf if t.outer else 1.0 for t in targets.targets])
    return np.clip((amp[:, tab] - start) / (end - start), 0.0, cap)


def transform_drives(adt: ADT) -> list[TransformDrive]:
    """Every Transform table of the ADT as a :class:`TransformDrive`, in table order."""
    out = []
    for ti, t in enumerate(adt.tables):
        fapu = adt.fapu_scale(t.fap)
        for tr in t.transforms:
            if tr.field == "rotation":
                axis = tr.neutral[:3] / np.linalg.norm(tr.neutral[:3])
                out.append(TransformDrive(ti, t.fap, t.name, tr.node, "rotation", axis, fapu * tr.rate))
            elif tr.field == "translation":
                out.append(TransformDrive(ti, t.fap, t.name, tr.node, "translation", tr.direction.copy(), fapu))
            else:
                out.append(TransformDrive(ti, t.fap, t.name, tr.node, "scale", tr.direction.copy(), 1.0))
    return out



@dataclass(frozen=True)
class SideShape:
    """One side (sign +1: F > 0, -1: F < 0) of one table on one mesh as a single blend shape
    with inbetweens (UsdSkel, Maya): weight ``w = max(sign * F, 0) / reach``, ``reach`` the
    |outermost border|; the primary shape is the motion at w = 1, the inbetween k the motion
    at the interior border ``inbetween_weights[k] * reach``.  Linear between them and linear
    past w = 1 (the ADT's extended end interval), so it is the ADT exactly.

    vertices    : (M,) int64 points moved by any interval of the side
    primary     : (M, 3) float64 mm; inbetweens : (K, M, 3) float64 mm, K = intervals - 1
    """

    table: int
    fap: int
    name: str
    sign: int
    reach: int
    inbetween_weights: tuple
    vertices: np.ndarray
    primary: np.ndarray
    inbetweens: np.ndarray

    @property
    def label(self) -> str:
        base = f"viseme_{self.name}" if self.fap == 1 else self.name
        return base if self.sign > 0 else f"{base}_neg"


def side_shapes(mt: MeshTargets) -> list[SideShape]:
    """The targets of ``mt`` grouped into one :class:`SideShape` per table and side, in the
    order the targets come (table order; negative side first)."""
    groups: dict[tuple[int, int], list[BlendTarget]] = {}
    for t in mt.targets:
        groups.setdefault((t.table, 1 if t.end > t.start else -1), []).append(t)
    out = []
    for (table, sign), ts in groups.items():
        ts = sorted(ts, key=lambda t: abs(t.start))
        verts = np.unique(np.concatenate([t.vertices for t in ts]))
        dense = np.zeros((len(ts), len(verts), 3))
        for k, t in enumerate(ts):
            dense[k, np.searchsorted(verts, t.vertices)] = t.displacements
        cum = np.cumsum(dense, axis=0)
        reach = abs(ts[-1].end)
        out.append(SideShape(table, ts[0].fap, ts[0].name, sign, reach,
                             tuple(abs(t.end) / reach for t in ts[:-1]), verts, cum[-1], cum[:-1]))
    return out


def side_weights(adt: ADT, shapes: list[SideShape], low: np.ndarray, viseme: np.ndarray | None = None,
                 expression: np.ndarray | None = None) -> np.ndarray:
    """(N, n_shapes) weights ``max(sign * F, 0) / reach`` for N frames (arguments as
    :func:`target_weights`)."""
    low = np.asarray(low, dtype=np.float64).reshape(-1, 68)
    n = len(low)
    vis = np.zeros((n, 3)) if viseme is None else np.asarray(viseme, dtype=np.float64).reshape(n, -1)[:, :3]
    exp = np.zeros((n, 4)) if expression is None else np.asarray(expression, dtype=np.float64).reshape(n, -1)[:, :4]
    amp = table_amplitudes(adt.tables, low, vis, exp)
    if not shapes:
        return np.zeros((n, 0))
    tab = np.array([s.table for s in shapes])
    sign = np.array([s.sign for s in shapes], dtype=np.float64)
    reach = np.array([s.reach for s in shapes], dtype=np.float64)
    return np.maximum(sign * amp[:, tab], 0.0) / reach
