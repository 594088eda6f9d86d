"""Evaluating Animation Definition Tables: FAP values -> deformed model.

Rule (DESIGN.md "The ADT text format"): a table for a FAP of unit U moves each listed vertex
by ``FAPU * sum_j len_j(F) * D_j`` where ``len_j(F)`` is the length of interval j that lies
between 0 and F (intervals on F's side of 0 only; the outermost intervals extend linearly
past the end borders).  FAPU = U0/1024 with U0 from the ADT's FAPU line, 1e-5 rad for AU,
and 1 for visemes and expressions.

High-level FAPs.  Viseme and expression tables are ordinary tables whose borders are in
intensity units 0..63 (FAPU 1):

- FAP 1 (viseme_select1 s1, viseme_select2 s2, viseme_blend b in 0..63): the table of viseme
  s1 is evaluated at amplitude b and the table of viseme s2 at 63 - b, which is
  ``viseme1 * b/63 + viseme2 * (1 - b/63)`` for linear tables (mpeg4-fba.md 1.4).
- FAP 2 (expression_select1 e1, intensity1 i1, expression_select2 e2, intensity2 i2): the
  table of e1 at amplitude i1 plus the table of e2 at i2.
- Selector 0 (none) and selectors without a table contribute nothing; the same viseme or
  expression selected twice gets both amplitudes summed.

Transforms: rotation keeps the table's axis, angle = neutral angle + r * F * FAPU (r the
table's angle rate, 1 by default); translation =
neutral + F * FAPU * direction; scale = neutral + F * direction (no FAPU).  Tables on the same
Transform field superpose: translations and scales add their offsets to the (shared) neutral
value; rotations compose as ``N . R(a_1, F_1 FAPU_1) . R(a_2, F_2 FAPU_2) ...`` in table order,
N the shared neutral rotation, which for tables about one axis is the sum of their angles on
that axis (then written with that axis exactly); otherwise the product's axis-angle.

Everything linear in the interval weights is compiled once (:func:`compile_adt`) into one
sparse matrix per IndexedFaceSet, stored as dense row blocks over spatially compact vertex
groups (:mod:`headmodel._row_blocks`), so a frame reads only the columns it uses (one compiled loop per mesh).  The
blocks are float32 by default, as players use: relative error below 1e-6 of a displacement
(1e-5 mm on a 10 mm move); ``dtype=np.float64`` keeps the tables' exact values.
:func:`evaluate_reference` is the plain per-table, per-interval loop, kept as the test oracle
and benchmark baseline.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from headmodel._row_blocks import RowBlocks
from headmodel.adt import ADT, ParameterTable, validate
from headmodel.fap_values import FAPValues, as_fap_values, fap_values
from headmodel.geometry import axis_angle_matrix, matrix_axis_angle
from headmodel.scenegraph import Scene

__all__ = ["FAPValues", "fap_values", "as_fap_values", "CompiledADT", "compile_adt",
           "evaluate_reference", "interval_lengths", "table_amplitudes"]

INTENSITY_MAX = 63.0
_BATCH = 16


def table_amplitudes(tables: list[ParameterTable], low: np.ndarray, viseme: np.ndarray,
                     expression: np.ndarray) -> np.ndarray:
    """Amplitude of each table for N frames at once.

    low : (N, 68), viseme : (N, 3), expression : (N, 4) (FAPValues fields stacked)
    returns (N, len(tables)) float64: low-level tables read their FAP, viseme tables get
    blend / 63 - blend by select1 / select2, expression tables intensity1 / intensity2.
    """
    fap = np.array([t.fap for t in tables], dtype=np.int64)
    sel = np.array([t.select for t in tables], dtype=np.float64)
    low = np.nan_to_num(np.asarray(low, dtype=np.float64).reshape(-1, 68))
    vis = np.asarray(viseme, dtype=np.float64).reshape(-1, 3)
    exp = np.asarray(expression, dtype=np.float64).reshape(-1, 4)
    amp = low[:, np.maximum(fap, 3) - 1]
    v = vis[:, 2:3] * (sel == vis[:, 0:1]) + (INTENSITY_MAX - vis[:, 2:3]) * (sel == vis[:, 1:2])
    e = exp[:, 1:2] * (sel == exp[:, 0:1]) + exp[:, 3:4] * (sel == exp[:, 2:3])
    return np.where(fap == 1, v, np.where(fap == 2, e, amp))


def _column_bounds(borders: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lo, hi, base, sign), each (K,): interval j's length is sign * (clip(F, lo, hi) - base)."""
    a, b = borders[:-1].astype(np.float64), borders[1:].astype(np.float64)
    pos = a >= 0
    lo, hi = a.copy(), b.copy()
    lo[0], hi[-1] = (-np.inf if not pos[0] else lo[0]), (np.inf if pos[-1] else hi[-1])
    return lo, hi, np.where(pos, lo, hi), np.where(pos, 1.0, -1.0)


def interval_lengths(borders: np.ndarray, F: float) -> np.ndarray:
    """(K,) interval lengths of the ADT rule for one table at amplitude F.

    borders : (K+1,) int64 strictly increasing, exactly one 0.  Interval j gets
    len([a, b] ∩ [0, F]) if b > 0 and F >= 0, len([a, b] ∩ [F, 0]) if a < 0 and F < 0, else
    0; the outermost intervals extend past the end borders.
    """
    lo, hi, base, sign = _column_bounds(np.asarray(borders, dtype=np.int64))
    return sign * (np.clip(F, lo, hi) - base)


class _TransformGroup:
    """The tables driving one field of one Transform (neutral shared, see module doc)."""

    def __init__(self, node: str, field: str):
        self.node, self.field = node, field
        self.neutral: np.ndarray | None = None
        self.tables: list[int] = []
        self.scale: list[float] = []
        self.vectors: list[np.ndarray] = []

    def finish(self) -> None:
        self.tables = np.array(self.tables, dtype=np.int64)
        self.scale = np.array(self.scale, dtype=np.float64)
        self.vectors = np.array(self.vectors, dtype=np.float64).reshape(-1, 3)
        if self.field == "rotation":
            axes = self.vectors / np.linalg.norm(self.vectors, axis=1, keepdims=True)
            ref = self.neutral[:3] / np.linalg.norm(self.neutral[:3])
            dots = axes @ ref
            self.one_axis = bool(np.all(np.abs(np.abs(dots) - 1.0) < 1e-12))
            self.sign = np.sign(dots)
            self.axes = axes

    def value(self, amp: np.ndarray) -> np.ndarray:
        """amp (n_tables,) -> the field value (4,) or (3,)."""
        f = amp[self.tables] * self.scale
        if self.field != "rotation":
            return self.neutral + f @ self.vectors
        if self.one_axis:
            return np.concatenate([self.neutral[:3], [self.neutral[3] + f @ self.sign]])
        m = axis_angle_matrix(self.neutral[:3], self.neutral[3])
        for axis, angle in zip(self.axes, f):
            m = m @ axis_angle_matrix(axis, angle)
        return matrix_axis_angle(m)


class CompiledADT:
    """An ADT bound to a scene's meshes, ready to evaluate many frames (see compile_adt).

    mesh_names     : tuple of animated IndexedFaceSet DEF names
    matrices       : name -> RowBlocks (3 V, n_columns); column c is the displacement
                     field (times FAPU) of one (table, interval) pair; ``.tocsr()`` shows it
    dtype          : storage dtype of the matrices (float32 or float64)
    neutral_points : name -> (V, 3) float64 neutral local points
    n_columns      : number of (table, interval) columns over all meshes
    """

    def __init__(self, adt: ADT, scene: Scene, dtype=np.float32):
        self.dtype = np.dtype(dtype)
        self.tables = list(adt.tables)
        meshes = scene.meshes()
        cols: list[tuple] = []                      # (table index, lo, hi, base, sign) per column
        entries: dict[str, list] = {}
        for ti, t in enumerate(self.tables):
            fapu = adt.fapu_scale(t.fap)
            for m in t.meshes:
                c0, k = len(cols), m.n_intervals
                lo, hi, base, sign = _column_bounds(m.borders)
                cols += [(ti, lo[j], hi[j], base[j], sign[j]) for j in range(k)]
                rows = 3 * m.vertices[:, None, None] + np.arange(3)[None, None, :]
                rc = np.broadcast_to(rows, (len(m.vertices), k, 3))
                cc = np.broadcast_to(c0 + np.arange(k)[None, :, None], rc.shape)
                entries.setdefault(m.node, []).append((rc.ravel(), cc.ravel(), fapu * m.displacements.ravel()))
        c = np.array(cols, dtype=np.float64).reshape(-1, 5)
        self._col_table = c[:, 0].astype(np.int64)
        self._lo, self._hi, self._base, self._sign = c[:, 1], c[:, 2], c[:, 3], c[:, 4]
        self.n_columns = len(cols)
        self.neutral_points = {name: meshes[name].points.copy() for name in entries}
        self.matrices = {}
        for name, parts in entries.items():
            r, cc, d = (np.concatenate(x) for x in zip(*parts))
            b = sp.csr_matrix((d, (r, cc)), shape=(3 * len(self.neutral_points[name]), self.n_columns))
            b.eliminate_zeros()
            self.matrices[name] = RowBlocks(b, self.neutral_points[name], dtype=self.dtype)
        self.mesh_names = tuple(self.matrices)
        self._groups = self._transform_groups(adt)
        self._fap = np.array([t.fap for t in self.tables], dtype=np.int64)
        self._sel = np.array([t.select for t in self.tables], dtype=np.float64)
        self._low_idx = np.maximum(self._fap, 3) - 1
        self._low_only = bool(np.all(self._fap >= 3))

    def _transform_groups(self, adt: ADT) -> list[_TransformGroup]:
        groups: dict[tuple[str, str], _TransformGroup] = {}
        for ti, t in enumerate(self.tables):
            for tr in t.transforms:
                g = groups.setdefault((tr.node, tr.field), _TransformGroup(tr.node, tr.field))
                if g.neutral is None:
                    g.neutral = tr.neutral.copy()
                g.tables.append(ti)
                g.scale.append(1.0 if tr.field == "scale" else adt.fapu_scale(t.fap)
                               * (tr.rate if tr.field == "rotation" else 1.0))
                g.vectors.append(tr.neutral[:3] if tr.field == "rotation" else tr.direction)
        for g in groups.values():
            g.finish()
        return list(groups.values())

    # -- per frame -----------------------------------------------------------------------
    def amplitudes(self, values) -> np.ndarray:
        """(n_tables,) amplitude of each table (ADT order) for one frame."""
        fv = as_fap_values(values)
        if self._low_only:                        # the common case: no viseme / expression tables
            return fv.low[self._low_idx]
        sel, vis, exp = self._sel, fv.viseme, fv.expression
        v = vis[2] * (sel == vis[0]) + (INTENSITY_MAX - vis[2]) * (sel == vis[1])
        e = exp[1] * (sel == exp[0]) + exp[3] * (sel == exp[2])
        return np.where(self._fap == 1, v, np.where(self._fap == 2, e, fv.low[self._low_idx]))

    def _weights(self, amp: np.ndarray) -> np.ndarray:
        f = amp[..., self._col_table]
        # minimum/maximum: np.clip's wrapper costs more than the arithmetic at this size
        return self._sign * (np.minimum(np.maximum(f, self._lo), self._hi) - self._base)

    def weights(self, values) -> np.ndarray:
        """(n_columns,) float64 interval lengths, one per (table, interval) column."""
        return self._weights(self.amplitudes(values))

    def deform(self, values) -> dict[str, np.ndarray]:
        """Animated local points: IndexedFaceSet name -> (V, 3) float64."""
        w = self._weights(self.amplitudes(values))
        return {name: b.matvec(w, base=self.neutral_points[name].ravel()).reshape(-1, 3)
                for name, b in self.matrices.items()}

    def transform_fields(self, values) -> dict[str, dict[str, np.ndarray]]:
        """Transform name -> {field: value}: rotation (4,) axis + angle, translation (3,),
        scale (3,), for every animated Transform field."""
        amp = self.amplitudes(values)
        out: dict[str, dict[str, np.ndarray]] = {}
        for g in self._groups:
            out.setdefault(g.node, {})[g.field] = g.value(amp)
        return out

    def apply(self, scene: Scene, values) -> Scene:
        """A deformed copy of ``scene`` (same node names): points and Transform fields set."""
        out = scene.copy()
        names = out.names()
        for name, pts in self.deform(values).items():
            names[name].points = pts
        for node, fields in self.transform_fields(values).items():
            for field, value in fields.items():
                setattr(names[node], field, value)
        return out

    def evaluate_batch(self, values: np.ndarray, viseme: np.ndarray | None = None,
                       expression: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Many frames, one dense matrix product per block: name -> (N, V, 3) float64 points.

        values : (N, 68) low-level amplitudes (FAPStream.values layout, NaN = 0);
        viseme : (N, >=3) select1, select2, blend; expression : (N, >=4) s1, i1, s2, i2.
        """
        low = np.asarray(values, dtype=np.float64).reshape(-1, 68)
        n = len(low)
        vis = np.zeros((n, 3)) if viseme is None else np.asarray(viseme, dtype=np.float64).reshape(n, -1)[:, :3]
        exp = np.zeros((n, 4)) if expression is None else np.asarray(expression, dtype=np.float64).reshape(n, -1)[:, :4]
        w = self._weights(table_amplitudes(self.tables, low, vis, exp)) if self.tables else np.zeros((n, 0))
        out = {}
        for name, b in self.matrices.items():
            pts = self.neutral_points[name]
            res = np.empty((n, len(pts), 3))
            for i in range(0, n, _BATCH):  # chunks keep the (chunk, 3 V) product in cache
                wc = w[i:i + _BATCH]
                res[i:i + len(wc)] = pts + b.matmat(wc).reshape(len(wc), -1, 3)
            out[name] = res
        return out

    @property
    def nbytes(self) -> int:
        """Bytes held by the compiled matrices (dense blocks + their index arrays)."""
        return sum(b.nbytes for b in self.matrices.values())


def compile_adt(adt: ADT, scene: Scene, dtype=np.float32) -> CompiledADT:
    """Bind ``adt`` to ``scene``'s meshes (checked with :func:`headmodel.adt.validate`).

    dtype : float32 (default, playback precision) or float64 (the tables' exact values).
    """
    validate(adt, scene)
    return CompiledADT(adt, scene, dtype)


# -- the reference -----------------------------------------------------------------------

def _reference_length(borders: np.ndarray, j: int, F: float) -> float:
    a, b, k = float(borders[j]), float(borders[j + 1]), len(borders) - 1
    if F >= 0 and b > 0:
        hi = F if j == k - 1 else min(b, F)
        return max(0.0, hi - max(a, 0.0))
    if F < 0 and a < 0:
        lo = F if j == 0 else max(a, F)
        return max(0.0, min(b, 0.0) - lo)
    return 0.0


def evaluate_reference(adt: ADT, scene: Scene, values) -> Scene:
    """The deformed copy of ``scene`` by a plain loop over tables and intervals.

    The test oracle and the benchmark baseline of :class:`CompiledADT`; same rules.
    """
    validate(adt, scene)
    fv = as_fap_values(values)
    amp = table_amplitudes(adt.tables, fv.low, fv.viseme, fv.expression)[0]
    out = scene.copy()
    names = out.names()
    fields: dict[tuple[str, str], list] = {}
    for t, F in zip(adt.tables, amp):
        fapu = adt.fapu_scale(t.fap)
        for m in t.meshes:
            pts = names[m.node].points
            for j in range(m.n_intervals):
                length = _reference_length(m.borders, j, float(F))
                if length:
                    pts[m.vertices] += fapu * length * m.displacements[:, j, :]
        for tr in t.transforms:
            fields.setdefault((tr.node, tr.field), []).append((tr, float(F), fapu))
    for (node, field), items in fields.items():
        setattr(names[node], field, _reference_field(field, items))
    return out


def _reference_field(field: str, items: list) -> np.ndarray:
    first = items[0][0]
    if field == "translation":
        return first.neutral + sum(F * fapu * tr.direction for tr, F, fapu in items)
    if field == "scale":
        return first.neutral + sum(F * tr.direction for tr, F, _ in items)
    if len(items) == 1:
        tr, F, fapu = items[0]
        return np.concatenate([tr.neutral[:3], [tr.neutral[3] + F * fapu * tr.rate]])
    m = axis_angle_matrix(first.neutral[:3], first.neutral[3])
    for tr, F, fapu in items:
        m = m @ axis_angle_matrix(tr.neutral[:3], F * fapu * tr.rate)
    return matrix_axis_angle(m)
