"""Motions of the generic head: amplitude (FAP units) -> world displacements {mesh: (V, 3)}.

Each low-level FAP is one :class:`Spec`: its motion and the amplitudes it is captured at.
Three kinds of motion, normalised on the FAP's feature point so that amplitude F moves the
point by F * FAPU along the FAP's positive direction (fap_table.csv ``positive_motion``):

- :class:`Linear`: displacement patterns, one per sign (mm per FAP unit); linear in F.
- :class:`Rotation`: each vertex turns by weight * angle(F) about an axis through a pivot
  (headmodel.makehuman.motions.rotate_weighted): the jaw, eyelids over the eyeball, eyeballs
  and the head (weight 1).  The angle is linear in F (rigid parts, so the synthesizer can
  write a Transform table) or solved per amplitude on the feature point (eyelids).
- :class:`Sum`: motions at amplitudes that follow an intensity 0..63 (visemes, expressions).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .context import AXES, Ctx
from adt_synthesis.synthesizer import Capture
from headmodel.makehuman.deform import nearest_displacement
from headmodel.makehuman.motions import root_nearest_zero, rotate_weighted

__all__ = ["Linear", "Rotation", "Sum", "Spec", "linear", "add", "scaled", "with_hair"]


def add(a: dict, b: dict, s: float = 1.0) -> dict:
    """{mesh: (V, 3)} a + s * b (new dict)."""
    out = {m: d.copy() for m, d in a.items()}
    for m, d in b.items():
        out[m] = out[m] + s * d if m in out else s * d
    return out


def scaled(a: dict, s: float) -> dict:
    return {m: s * d for m, d in a.items()}


@dataclass
class Linear:
    """pos / neg: {mesh: (V, 3)} displacement per FAP unit for F > 0 / per unit of |F| for
    F < 0 (None: unidirectional)."""

    pos: dict
    neg: dict | None = None

    def displacement(self, a: float) -> dict:
        if a >= 0:
            return scaled(self.pos, a)
        if self.neg is None:
            raise ValueError("negative amplitude of a unidirectional motion")
        return scaled(self.neg, -a)


def _fp_axis(ctx: Ctx, fap) -> tuple[int, float]:
    return AXES[fap.positive_motion]


def linear(ctx: Ctx, fap, label: str, pos: dict, neg: dict | None = "mirror") -> Linear:
    """A :class:`Linear` from raw patterns (any scale), each scaled so feature point
    ``label`` moves FAPU per unit along the FAP's direction (``neg`` against it).
    neg 'mirror': -pos (motion linear through 0); None: unidirectional."""
    axis, sign = _fp_axis(ctx, fap)
    unit = ctx.unit_mm(fap.unit)

    def norm(pat, want):
        d = ctx.fp_motion(pat, label)[axis]
        if abs(d) < 1e-9:
            raise ValueError(f"FAP {fap.name}: pattern does not move {label} along axis {axis}")
        return scaled(pat, want * unit / d)

    p = norm(pos, sign)
    if isinstance(neg, str):
        n = scaled(p, -1.0) if fap.bidirectional else None
    else:
        n = None if neg is None else norm(neg, -sign)
    return Linear(p, n)


@dataclass
class Rotation:
    """weights {mesh: (V,)}; pivot (3,); axis (3,) unit; angle: radians per FAP unit
    (``rate``) or, with ``solve_on`` = (label, axis index, mm per unit), solved per
    amplitude so the feature point's coordinate moves amplitude * mm per unit."""

    ctx: Ctx
    weights: dict
    pivot: np.ndarray
    axis: np.ndarray
    rate: float | None = None
    solve_on: tuple | None = None
    max_angle: float = 1.5
    _cache: dict = field(default_factory=dict, repr=False)

    def angle(self, a: float) -> float:
        if self.rate is not None or a == 0:
            return (self.rate or 0.0) * a
        if a not in self._cache:
            self._cache[a] = self._solve(a)
        return self._cache[a]

    def _solve(self, a: float) -> float:
        label, ax, mm = self.solve_on
        want = a * mm

        def f(th):
            return self.ctx.fp_motion(self._disp(th), label)[ax] - want

        angle = root_nearest_zero(f, self.max_angle, 61)
        if angle is None:
            raise ValueError(f"amplitude {a} out of reach of this rotation")
        return angle

    def _disp(self, th: float) -> dict:
        out = {}
        for m, w in self.weights.items():
            P = self.ctx.world[m]
            out[m] = rotate_weighted(P, w, self.pivot, self.axis, th) - P
        return out

    def displacement(self, a: float) -> dict:
        return self._disp(self.angle(a))


@dataclass
class Sum:
    """parts [(motion, amplitude at full intensity, power)]: at intensity i each motion is at
    amplitude a * (i / 63) ** power (power > 1: an accelerating onset)."""

    parts: list

    def displacement(self, i: float) -> dict:
        out: dict = {}
        t = i / 63.0
        for motion, a, power in self.parts:
            out = add(out, motion.displacement(a * t ** power))
        return out


def with_hair(ctx: Ctx, disp: dict) -> dict:
    """The Hair follows the scalp: where the Face moves and the Hair was not given, each
    hair vertex takes the inverse-distance blend of its 8 nearest Face vertices' motion."""
    if "Face" not in disp or "Hair" in disp or "Hair" not in ctx.world:
        return disp

    moving = np.linalg.norm(disp["Face"], axis=1) > 0
    if not moving.any():
        return disp
    h = nearest_displacement(ctx.world["Hair"], ctx.world["Face"], disp["Face"], k=8)
    return {**disp, "Hair": h} if np.abs(h).max() > 1e-4 else disp


@dataclass
class Spec:
    """One parameter to capture: fap 1..68, name, motion, amplitudes (FAP units)."""

    fap: int
    name: str
    motion: object
    amplitudes: list

    def captures(self, ctx: Ctx):
        """Capture objects for the synthesizer (local points of every moved mesh)."""

        out = []
        for a in self.amplitudes:
            disp = with_hair(ctx, self.motion.displacement(float(a)))
            pts = {m: ctx.local(m, ctx.world[m] + d) for m, d in disp.items() if np.abs(d).max() > 0}
            out.append(Capture(self.fap, self.name, float(a), pts))
        return out
