"""A parsed animation script -> a FAP stream, through one model's temporal parameters.

The same :class:`~pipeline.script.Script` gives different streams for models whose TEMPORAL
blocks differ: expression onsets and offsets take the model's durations and curve shapes,
blinks its duration and (for ``blinks``) its rhythm, nods and turns its time constants,
and the mouth-closure rule holds back the expressions the model lists while a viseme that
needs closed lips is spoken.
"""

from __future__ import annotations

import numpy as np

from headmodel.faps import EXPRESSIONS, VISEMES, fap_number
from headmodel.formats.fap import FAPStream
from headmodel.temporal import TemporalParameters, curve, expression_envelope
from pipeline.script import Script

__all__ = ["script_to_stream", "FULL_BLINK_IRISD"]

# IRISD0 is the lid-to-lid opening of the neutral eye, so 1024 IRISD units close the eye
FULL_BLINK_IRISD = 1024.0
AU = 1e-5
_LIDS = [fap_number("close_t_l_eyelid") - 1, fap_number("close_t_r_eyelid") - 1]
_PITCH, _YAW = fap_number("head_pitch") - 1, fap_number("head_yaw") - 1


def script_to_stream(script: Script, temporal: TemporalParameters, *, seed: int = 0,
                     name: str = "HeadForge", viseme_track=None) -> FAPStream:
    """Frames at ``script.fps`` covering the script; every FAP the script drives is sent in
    every frame, so readers that hold and readers that zero untransmitted FAPs agree.
    ``viseme_track`` ((n, 4) viseme fields, (n,) weight of lip-closing visemes) replaces the
    script's own visemes (speech: :mod:`pipeline.speech.talk`)."""
    n = int(np.ceil(script.end_s() * script.fps)) + 1
    t = np.arange(n) / script.fps
    rng = np.random.default_rng(seed)
    values = np.full((n, 68), np.nan)
    viseme, closure_w = _visemes(script, t, temporal) if viseme_track is None else viseme_track
    expression = _expressions(script, t, temporal, closure_w, rng)
    if script.blinks_at or script.auto_blinks:
        values[:, _LIDS] = _blinks(script, t, temporal, rng)[:, None]
    if script.nods:
        values[:, _PITCH] = _nods(script, t, temporal)
    if script.turns:
        values[:, _YAW] = _turns(script, t, temporal)
    return FAPStream(script.fps, name, "2.1", values, viseme=viseme, expression=expression)


def _expressions(script: Script, t, temporal: TemporalParameters, closure_w, rng) -> np.ndarray:
    """(n, 6) expression fields: the two strongest requests per frame."""
    n = len(t)
    out = np.zeros((n, 6), dtype=np.int64)
    if not script.expressions:
        return out
    levels = np.zeros((n, len(EXPRESSIONS)))
    held_back = set(temporal.mouth_closure.expressions)
    for name, level, start, length in script.expressions:
        env = expression_envelope(temporal.expression(name), t, start, length, rng) * level
        if name in held_back:
            env = env * (1.0 - closure_w)
        levels[:, EXPRESSIONS.index(name)] = np.maximum(levels[:, EXPRESSIONS.index(name)], env)
    order = np.argsort(-levels, axis=1, kind="stable")
    rows = np.arange(n)
    for slot, col in ((0, 0), (1, 2)):
        sel = order[:, slot]
        inten = np.rint(63 * levels[rows, sel]).astype(np.int64)
        out[:, col] = np.where(inten > 0, sel, 0)
        out[:, col + 1] = inten
    return out


def _visemes(script: Script, t, temporal: TemporalParameters) -> tuple[np.ndarray, np.ndarray]:
    """(n, 4) viseme fields with a cross-fade into the next viseme over the last 30 % of each,
    and (n,) the weight of lip-closing visemes (for the mouth-closure rule)."""
    n = len(t)
    out = np.zeros((n, 4), dtype=np.int64)
    closing = np.zeros(n)
    need_closed = {VISEMES.index(v) for v in temporal.mouth_closure.visemes if v in VISEMES}
    seq = sorted(script.visemes, key=lambda v: v[1])
    for k, (name, start, length) in enumerate(seq):
        inside = (t >= start) & (t < start + length)
        if not inside.any():
            continue
        v1 = VISEMES.index(name)
        nxt = seq[k + 1] if k + 1 < len(seq) and abs(seq[k + 1][1] - (start + length)) < 1e-9 else None
        v2 = VISEMES.index(nxt[0]) if nxt else 0
        x = (t[inside] - start) / length
        w1 = 1.0 - curve("ease_in_out", (x - 0.7) / 0.3) if nxt else np.ones(inside.sum())
        out[inside, 0], out[inside, 1] = v1, v2
        out[inside, 2] = np.rint(63 * w1).astype(np.int64)
        closing[inside] = w1 * (v1 in need_closed) + (1 - w1) * (v2 in need_closed)
    return out, closing


def _blinks(script: Script, t, temporal: TemporalParameters, rng) -> np.ndarray:
    b = temporal.blink
    times = list(script.blinks_at)
    if script.auto_blinks:
        s = float(rng.lognormal(np.log(b.interval_median_s), b.interval_sigma)) * rng.uniform(0.2, 1.0)
        while s < t[-1]:
            times.append(s)
            s += float(rng.lognormal(np.log(b.interval_median_s), b.interval_sigma))
    lid = np.zeros(len(t))
    for s in times:
        x = (t - s) / b.duration_s
        bump = np.where((x >= 0) & (x <= 1), np.sin(np.pi * np.clip(x, 0, 1)), 0.0)
        lid = np.maximum(lid, bump)
    return FULL_BLINK_IRISD * b.closure * lid


def _nods(script: Script, t, temporal: TemporalParameters) -> np.ndarray:
    """A nod dips and returns: a * (x e^(1-x)) with x = (t - start) / tau, peak at tau."""
    tau = temporal.head.nod_s
    out = np.zeros(len(t))
    for start, amp in script.nods:
        x = np.clip((t - start) / tau, 0.0, None)
        out += (amp / AU) * x * np.exp(1.0 - x)
    return out


def _turns(script: Script, t, temporal: TemporalParameters) -> np.ndarray:
    """Head yaw approaches each new target with the model's first-order time constant."""
    tau = temporal.head.turn_s
    yaw = np.zeros(len(t))
    current = 0.0
    for start, target in sorted(script.turns):
        after = t >= start
        yaw[after] = current + (target / AU - current) * (1.0 - np.exp(-(t[after] - start) / tau))
        current = target / AU
    return yaw
