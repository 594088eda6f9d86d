"""Temporal animation definition parameters: how a model behaves in time.

The second seed paper (3.3.2) makes the model, not the stream, own its timing: "smile for 5
seconds" becomes an onset, a climax and an offset whose shapes and durations belong to the
person, and blinks and nods come at the person's own rhythm.  A model keeps them in its ADT
file as ``TEMPORAL`` blocks.  The grammar (line-oriented, like the rest of the ADT file)::

    TEMPORAL expression joy
    onset: 0.40 ease_in_out        # seconds, curve shape
    climax: 0.92 0.05              # held level (fraction of the requested intensity), tremor
    offset: 0.80 ease_out
    TEMPORAL blink
    interval: 3.8 0.45             # lognormal: median seconds, sigma of log
    duration: 0.16                 # seconds for close + open
    closure: 1.0                   # fraction of a full lid closure
    TEMPORAL head
    nod: 0.30                      # time constant of a nod, seconds
    turn: 0.55                     # time constant of a head turn, seconds
    TEMPORAL mouth_closure
    visemes: PP FF                 # visemes that need the lips closed
    expressions: joy surprise      # expressions that open the mouth, held back during them

A block ends at a blank line or the next ``MIAP``/``TEMPORAL`` line.  Shapes are ``linear``,
``ease_in``, ``ease_out``, ``ease_in_out`` (smoothstep) and ``sine``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel import adt as adt_mod
from headmodel.errors import InputError
from pathlib import Path

__all__ = ["ExpressionTiming", "BlinkTiming", "HeadTiming", "MouthClosure", "TemporalParameters",
           "curve", "expression_envelope", "SHAPES", "read_temporal_file",
           "temporal_text", "random_temporal"]

SHAPES = ("linear", "ease_in", "ease_out", "ease_in_out", "sine")


def curve(shape: str, x: np.ndarray) -> np.ndarray:
    """Monotone 0->1 ramp of the given shape; x (n,) clipped to [0, 1]; returns (n,)."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    if shape == "linear":
        return x
    if shape == "ease_in":
        return x * x
    if shape == "ease_out":
        return 1.0 - (1.0 - x) ** 2
    if shape == "ease_in_out":
        return x * x * (3.0 - 2.0 * x)
    if shape == "sine":
        return 0.5 - 0.5 * np.cos(np.pi * x)
    raise ValueError(f"unknown curve shape {shape!r} (expected one of {', '.join(SHAPES)})")


@dataclass(frozen=True)
class ExpressionTiming:
    onset_s: float = 0.5
    onset_shape: str = "ease_in_out"
    climax_level: float = 1.0
    climax_tremor: float = 0.0
    offset_s: float = 0.7
    offset_shape: str = "ease_out"


@dataclass(frozen=True)
class BlinkTiming:
    interval_median_s: float = 4.0
    interval_sigma: float = 0.5
    duration_s: float = 0.15
    closure: float = 1.0


@dataclass(frozen=True)
class HeadTiming:
    nod_s: float = 0.35
    turn_s: float = 0.5


@dataclass(frozen=True)
class MouthClosure:
    visemes: tuple[str, ...] = ("PP",)
    expressions: tuple[str, ...] = ("joy", "surprise")


@dataclass(frozen=True)
class TemporalParameters:
    """All of a model's temporal behaviour; ``expressions`` maps expression name -> timing."""

    expressions: dict = field(default_factory=dict)
    blink: BlinkTiming = BlinkTiming()
    head: HeadTiming = HeadTiming()
    mouth_closure: MouthClosure = MouthClosure()

    def expression(self, name: str) -> ExpressionTiming:
        return self.expressions.get(name, ExpressionTiming())

    # -- TEMPORAL blocks -------------------------------------------------------------
    def to_blocks(self) -> list[tuple[str, str, list[tuple[str, list[str]]]]]:
        """[(kind, name, [(key, values)])] in a stable order, for the ADT writer."""
        out = []
        for name in sorted(self.expressions):
            e = self.expressions[name]
            out.append(("expression", name, [
                ("onset", [_num(e.onset_s), e.onset_shape]),
                ("climax", [_num(e.climax_level), _num(e.climax_tremor)]),
                ("offset", [_num(e.offset_s), e.offset_shape]),
            ]))
        b = self.blink
        out.append(("blink", "", [("interval", [_num(b.interval_median_s), _num(b.interval_sigma)]),
                                  ("duration", [_num(b.duration_s)]), ("closure", [_num(b.closure)])]))
        out.append(("head", "", [("nod", [_num(self.head.nod_s)]), ("turn", [_num(self.head.turn_s)])]))
        m = self.mouth_closure
        out.append(("mouth_closure", "", [("visemes", list(m.visemes)), ("expressions", list(m.expressions))]))
        return out

    @classmethod
    def from_blocks(cls, blocks) -> "TemporalParameters":
        """Inverse of :meth:`to_blocks`; ValueError naming the block and key on bad values.

        blocks : iterable of (kind, name, [(key, values)]); unknown kinds are ignored so
        later versions can add blocks.
        """
        exprs, blink, head, mouth = {}, BlinkTiming(), HeadTiming(), MouthClosure()
        for kind, name, items in blocks:
            kv = {k: list(v) for k, v in items}
            where = f"TEMPORAL {kind} {name}".strip()
            try:
                if kind == "expression":
                    d = ExpressionTiming()
                    on = kv.get("onset", [d.onset_s, d.onset_shape])
                    cl = kv.get("climax", [d.climax_level, d.climax_tremor])
                    off = kv.get("offset", [d.offset_s, d.offset_shape])
                    t = ExpressionTiming(float(on[0]), _shape(on[1] if len(on) > 1 else d.onset_shape),
                                         float(cl[0]), float(cl[1]) if len(cl) > 1 else 0.0,
                                         float(off[0]), _shape(off[1] if len(off) > 1 else d.offset_shape))
                    if t.onset_s < 0 or t.offset_s < 0:
                        raise ValueError("durations must be >= 0")
                    exprs[name] = t
                elif kind == "blink":
                    iv = kv.get("interval", [blink.interval_median_s, blink.interval_sigma])
                    blink = BlinkTiming(float(iv[0]), float(iv[1]),
                                        float(kv.get("duration", [blink.duration_s])[0]),
                                        float(kv.get("closure", [blink.closure])[0]))
                    if blink.interval_median_s <= 0 or blink.duration_s <= 0:
                        raise ValueError("blink interval and duration must be > 0")
                elif kind == "head":
                    head = HeadTiming(float(kv.get("nod", [head.nod_s])[0]),
                                      float(kv.get("turn", [head.turn_s])[0]))
                elif kind == "mouth_closure":
                    mouth = MouthClosure(tuple(kv.get("visemes", mouth.visemes)),
                                         tuple(kv.get("expressions", mouth.expressions)))
            except (ValueError, IndexError) as e:
                raise ValueError(f"{where}: {e}") from None
        return cls(exprs, blink, head, mouth)


def _num(x: float) -> str:
    return repr(float(x))


def _shape(s: str) -> str:
    if s not in SHAPES:
        raise ValueError(f"unknown curve shape {s!r} (expected one of {', '.join(SHAPES)})")
    return s


def expression_envelope(timing: ExpressionTiming, t: np.ndarray, start_s: float, length_s: float,
                        rng: np.random.Generator | None = None) -> np.ndarray:
    """Intensity factor 0..1 of an expression request over time.

    t : (n,) seconds; the request holds from ``start_s`` for ``length_s`` seconds: the onset
    starts at ``start_s``, the climax holds until ``start_s + length_s``, then the offset
    decays.  A request shorter than the onset ramps only part of the way.  returns (n,).
    """
    t = np.asarray(t, dtype=np.float64)
    rel = t - start_s
    on = curve(timing.onset_shape, rel / timing.onset_s) if timing.onset_s > 0 else (rel >= 0) * 1.0
    level = on * timing.climax_level
    if timing.climax_tremor > 0 and rng is not None:
        level = level * (1.0 + timing.climax_tremor * np.sin(2 * np.pi * 0.7 * rel + rng.uniform(0, 6.3)))
    # the level the offset decays from: where the onset got to when the request ended
    reached = (float(curve(timing.onset_shape, np.array([length_s / timing.onset_s]))[0])
               if timing.onset_s > 0 else 1.0) * timing.climax_level
    after = t >= start_s + length_s
    if timing.offset_s > 0:
        decay = 1.0 - curve(timing.offset_shape, (t - start_s - length_s) / timing.offset_s)
    else:
        decay = np.zeros_like(t)
    level = np.where(after, reached * decay, level)
    return np.where(rel < 0, 0.0, np.clip(level, 0.0, 1.0))


def read_temporal_file(path) -> "TemporalParameters":
    """TEMPORAL blocks from a file of their own (the ADT grammar without tables); InputError
    naming the file and line on bad text."""

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read temporal parameters ({e})", path=path) from None
    # the ADT parser owns the grammar: give it the two header lines it requires
    header = adt_mod.HEADER + "\nFAPU ES0 1 IRISD0 1 ENS0 1 MNS0 1 MW0 1\n"
    try:
        blocks = adt_mod.parse(header + text, path).temporal
        return TemporalParameters.from_blocks(blocks)
    except InputError as e:
        if e.line is not None and e.line > 2:
            raise InputError(str(e).split(": ", 1)[-1].split(": ", 1)[-1], path=path, line=e.line - 2) from None
        raise
    except ValueError as e:
        raise InputError(str(e), path=path) from None


def temporal_text(tp: "TemporalParameters") -> str:
    """The TEMPORAL blocks of ``tp`` as text (what :func:`read_temporal_file` reads)."""
    lines = []
    for kind, name, fields in tp.to_blocks():
        lines.append(f"TEMPORAL {kind} {name}".rstrip())
        lines += [f"{key}: {' '.join(values)}" for key, values in fields]
        lines.append("")
    return "\n".join(lines)


def random_temporal(rng, expressions=("joy", "sadness", "anger", "fear", "disgust", "surprise")
                    ) -> "TemporalParameters":
    """A plausible random temporal personality (for synthetic subjects): onsets 0.15-1.2 s,
    offsets 0.3-1.5 s, blinks every 2.5-6 s lasting 0.1-0.3 s, nods and turns 0.2-0.8 s."""
    exprs = {e: ExpressionTiming(round(float(rng.uniform(0.15, 1.2)), 3), str(rng.choice(SHAPES[1:])),
                                 round(float(rng.uniform(0.7, 1.0)), 3), 0.0,
                                 round(float(rng.uniform(0.3, 1.5)), 3), str(rng.choice(SHAPES[1:])))
             for e in expressions}
    blink = BlinkTiming(round(float(rng.uniform(2.5, 6.0)), 3), round(float(rng.uniform(0.3, 0.6)), 3),
                        round(float(rng.uniform(0.1, 0.3)), 3), 1.0)
    head = HeadTiming(round(float(rng.uniform(0.2, 0.6)), 3), round(float(rng.uniform(0.3, 0.8)), 3))
    return TemporalParameters(exprs, blink, head)
