"""The three kinds of ground-truth motion a synthetic FAP is made of.

Every motion maps an amplitude (FAP units) to world displacements of the head's meshes,
{mesh: (V, 3)}, relative to the subject's neutral, and is normalised on its feature point:
the feature point's coordinate along the FAP's direction moves by

    sign * a_max * FAPU * g(a / a_max)        (FAPU = the subject's U0 / 1024, mm)

with g(t) = t for rigid and linear motions (so the feature point honours the FAP's unit
exactly) and g(t) = t**p for an accelerating one (a smile).  What is not linear is the rest
of the motion: rotations move along arcs, weighted rotations bend the skin, two units
blend.

- :class:`UnitMotion`: a MakeHuman expression unit (linear offsets) scaled along g.
- :class:`RotationMotion`: a rotation about an axis through a pivot, each vertex turning by
  its weight times the angle (jaw about its joint, eyelid over the eyeball, a rigid eyeball
  with weight 1); the angle for an amplitude is solved on the feature point.
- :class:`CompositeMotion`: the sum of others (expressions, visemes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# a unit that moves some vertex this many times farther than its feature point is the wrong unit
MAX_SPREAD = 4.0

__all__ = ["FPRef", "UnitMotion", "RotationMotion", "CompositeMotion", "rotate_weighted", "root_nearest_zero"]


@dataclass(frozen=True)
class FPRef:
    """A feature point on a mesh: vertex indices (k,) and weights (k,) summing to 1."""

    mesh: str
    vertices: np.ndarray
    weights: np.ndarray

    def position(self, world: dict[str, np.ndarray]) -> np.ndarray:
        return self.weights @ world[self.mesh][self.vertices]


def rotate_weighted(P: np.ndarray, w: np.ndarray, pivot: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """P (N, 3) each turned by w (N,) * angle radians about ``axis`` (3,) through ``pivot`` (3,).

    Rodrigues per point, so every point moves on a circle about the axis.
    """
    k = axis / np.linalg.norm(axis)
    th = (w * angle)[:, None]
    v = P - pivot
    c, s = np.cos(th), np.sin(th)
    return pivot + v * c + np.cross(k, v) * s + np.outer(v @ k, k) * (1 - c)


@dataclass
class UnitMotion:
    """Linear offsets, one pattern per sign of the amplitude.

    pos, neg : {mesh: (V, 3)} displacement patterns (mm) for a > 0 and a < 0 (neg may be
               None for a unidirectional FAP); each is scaled so that at |a| = a_max the
               feature point moves sign * a_max * FAPU along ``axis``
    power    : exponent p of g(t) = t**p on the positive side (the negative side is linear)
    """

    fp: FPRef
    axis: int
    sign: float
    fapu: float
    a_max: float
    a_min: float
    pos: dict
    neg: dict | None = None
    power: float = 1.0

    def __post_init__(self) -> None:
        self._scale = {}
        for key, pat, amp in (("pos", self.pos, self.a_max), ("neg", self.neg, self.a_min)):
            if pat is None or amp == 0:
                continue
            d = self.fp.weights @ pat[self.fp.mesh][self.fp.vertices]
            want = self.sign * amp * self.fapu
            if abs(d[self.axis]) < 1e-9:
                raise ValueError(f"motion pattern does not move its feature point along axis {self.axis}")
            self._scale[key] = want / d[self.axis]
            peak = max(np.abs(v).max() for v in pat.values()) * abs(self._scale[key])
            if peak > MAX_SPREAD * abs(want):
                raise ValueError(f"the pattern moves other vertices {peak / abs(want):.1f} times as far as "
                                 f"its feature point (at most {MAX_SPREAD}): it does not drive this point")

    def displacement(self, a: float, world0: dict) -> dict:
        key, amp = ("pos", self.a_max) if a >= 0 else ("neg", self.a_min)
        if a == 0 or key not in self._scale:
            if a != 0:
                raise ValueError(f"amplitude {a} on the side this FAP does not move")
            return {}
        t = a / amp                                  # in [0, 1] inside the range, both signs
        s = self._scale[key] * t ** (self.power if key == "pos" else 1.0)
        pat = self.pos if key == "pos" else self.neg
        return {m: s * d for m, d in pat.items()}


@dataclass
class RotationMotion:
    """Weighted rotation about ``axis`` through ``pivot``.

    weights : {mesh: (V,) float in [0, 1]} (meshes not named do not move)
    glide   : (3,) mm per radian of translation, weighted like the rotation (condyle slide)
    angle_per_unit : None to solve the angle on the feature point (sign * a * FAPU along
                     ``axis``), or radians per FAP unit (eyeballs: 1e-5, angle = a * AU)
    """

    fp: FPRef
    axis: int
    sign: float
    fapu: float
    pivot: np.ndarray
    rot_axis: np.ndarray
    weights: dict
    angle_per_unit: float | None = None
    max_angle: float = 1.2
    glide: np.ndarray | None = None
    """(3,) mm per radian the weighted vertices also translate (a hinge that slides)."""

    def __post_init__(self) -> None:
        self._angles: dict[float, float] = {}     # amplitude -> solved angle (world0 is fixed)

    def _move(self, P: np.ndarray, w: np.ndarray, th: float) -> np.ndarray:
        Q = rotate_weighted(P, w, self.pivot, self.rot_axis, th)
        if self.glide is not None:
            Q = Q + (w * th)[:, None] * np.asarray(self.glide)
        return Q

    def angle(self, a: float, world0: dict) -> float:
        if self.angle_per_unit is not None:
            return a * self.angle_per_unit
        if a == 0:
            return 0.0
        if a not in self._angles:
            self._angles[a] = self._solve(a, world0)
        return self._angles[a]

    def _solve(self, a: float, world0: dict) -> float:
        m = self.fp.mesh
        P = world0[m][self.fp.vertices]
        w = self.weights[m][self.fp.vertices]
        start = self.fp.weights @ P
        want = self.sign * a * self.fapu

        def f(th: float) -> float:
            return (self.fp.weights @ self._move(P, w, th))[self.axis] - start[self.axis] - want

        angle = root_nearest_zero(f, self.max_angle, 49)
        if angle is None:
            raise ValueError(f"amplitude {a} is out of this motion's reach")
        return angle

    def displacement(self, a: float, world0: dict) -> dict:
        th = self.angle(a, world0)
        if th == 0.0:
            return {}                        # exactly the neutral, not a rotation by zero
        out = {}
        for m, w in self.weights.items():
            P = world0[m]
            out[m] = self._move(P, w, th) - P
        return out


@dataclass
class CompositeMotion:
    """Sum of motions at amplitudes given by ``schedule(intensity) -> [(motion, a), ...]``."""

    parts: list
    max_intensity: float = 63.0

    def displacement(self, i: float, world0: dict) -> dict:
        out: dict = {}
        t = i / self.max_intensity
        for motion, a_full, power in self.parts:
            a = a_full * (abs(t) ** power) * np.sign(t)
            for m, d in motion.displacement(a, world0).items():
                out[m] = out[m] + d if m in out else d.copy()
        return out


def root_nearest_zero(f, max_angle: float, n: int) -> float | None:
    """The root of the scalar f(angle) in [-max_angle, max_angle] nearest 0, or None.

    The sign changes over n grid angles bracket the roots; the one nearest zero is the
    motion that starts from the neutral, refined by brentq."""
    from scipy.optimize import brentq

    grid = np.linspace(-max_angle, max_angle, n)
    vals = np.array([f(t) for t in grid])
    cross = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    if not len(cross):
        return None
    k = cross[np.argmin(np.abs(grid[cross]))]
    return float(brentq(f, grid[k], grid[k + 1], xtol=1e-12))
