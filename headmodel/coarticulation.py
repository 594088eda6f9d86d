"""Coarticulation: timed visemes -> per-frame viseme weights -> MPEG-4 FAP 1 fields.

Cohen and Massaro's dominance model (Computer Animation '93, cited by the second seed paper):
each speech segment s (one phoneme, with its viseme) has a dominance over time

    D_s(t) = alpha_s * exp(-theta_a * (c_s - t))   for t <  c_s   (anticipation)
    D_s(t) = alpha_s * exp(-theta_c * (t - c_s))   for t >= c_s   (carry-over)

around its centre c_s, and the mouth at time t is the dominance-weighted mean of the
segments' targets, so visemes blend into each other and the next one is anticipated.  Here
the targets are the visemes themselves: the weight of viseme v is
``W_v(t) = sum_{s: v_s = v} D_s(t) / sum_s D_s(t)``.  ``alpha`` is per viseme (lip rounding
and closures dominate, velars and /h/ take their neighbours' shape); the two rates are
shared by all segments, which makes every segment's weight peak exactly at its centre
(between two centres a neighbour's share of the dominance only grows towards it), the
property the lip-sync test measures.

Closures win.  A bilabial must close the lips whatever its neighbours are, so a closure
viseme's weight is 1 over the middle of its segment (at least ``min_hold_s`` each side of
the centre, so a frame at the centre always has it) and ramps back to the dominance weight
over ``closure_ramp_s``; the other weights are scaled down to keep the sum 1.

FAP 1 carries two visemes and a blend (mpeg4-fba.md 1.4: viseme1 * blend/63 + viseme2 *
(1 - blend/63)), so each frame sends its two heaviest visemes with
``blend = round(63 * W1 / (W1 + W2))``; viseme 0 (sil) is the neutral mouth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from headmodel.faps import VISEMES

__all__ = ["DominanceOptions", "viseme_weights", "viseme_fields", "viseme_amplitudes",
           "DEFAULT_ALPHA"]

# dominance magnitude per viseme; rounding (oh, ou, CH) and lip contacts (PP, FF) are the
# strong ones in Cohen-Massaro's fits, tongue-only consonants the weak ones
DEFAULT_ALPHA = {"sil": 0.5, "PP": 1.0, "FF": 0.9, "TH": 0.6, "DD": 0.45, "kk": 0.3, "CH": 0.8,
                 "SS": 0.6, "nn": 0.4, "RR": 0.5, "aa": 0.7, "E": 0.55, "ih": 0.6, "oh": 0.8,
                 "ou": 0.9}


_CHUNK = 1024
_REACH_S = 1.5


@dataclass(frozen=True)
class DominanceOptions:
    """alpha : {viseme name: dominance magnitude > 0}; theta_anticipation_per_s /
    theta_carryover_per_s : decay rates (1/s) before and after a segment's centre (smaller
    anticipation rate: the next viseme is prepared earlier than the last one lingers);
    closures : visemes whose weight is forced to 1 around their centre; closure_hold_share :
    the share of a closure segment, each side of its centre, held at 1; closure_ramp_s : the
    ramp from the hold back to the dominance weight."""

    alpha: dict = field(default_factory=lambda: dict(DEFAULT_ALPHA))
    theta_anticipation_per_s: float = 16.0
    theta_carryover_per_s: float = 24.0
    closures: tuple[str, ...] = ("PP",)
    closure_hold_share: float = 0.3
    closure_ramp_s: float = 0.03


def viseme_weights(visemes, starts_s, durations_s, t, *, options: DominanceOptions = DominanceOptions(),
                   min_hold_s: float = 0.0) -> np.ndarray:
    """Per-frame weights of the 15 visemes (0 = sil) from timed segments.

    visemes : (S,) viseme ids 0..14; starts_s, durations_s : (S,) seconds (durations > 0);
    t : (n,) seconds.  returns (n, 15) float64, rows summing to 1.
    """
    v = np.asarray(visemes, dtype=np.int64).reshape(-1)
    a = np.asarray(starts_s, dtype=np.float64).reshape(-1)
    d = np.asarray(durations_s, dtype=np.float64).reshape(-1)
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if not (len(v) == len(a) == len(d)):
        raise ValueError("visemes, starts and durations must have the same length")
    if len(v) and (v.min() < 0 or v.max() >= len(VISEMES) or not (d > 0).all()):
        raise ValueError("viseme ids must be 0..14 and durations > 0")
    alpha = np.array([float(options.alpha.get(name, 0.5)) for name in VISEMES])
    if not (alpha > 0).all():
        raise ValueError("every dominance alpha must be > 0")
    return _weights(v, a, d, t, alpha, options, float(min_hold_s))


def _weights(v, a, d, t, alpha, o: DominanceOptions, min_hold_s: float) -> np.ndarray:
    n = len(t)
    out = np.zeros((n, len(VISEMES)))
    if len(v) == 0:
        out[:, 0] = 1.0
        return out
    c = a + 0.5 * d
    # frames in chunks against the segments near them: an hour of speech would otherwise be
    # a (frames x phonemes) matrix of gigabytes; beyond REACH_S a segment's dominance is
    # below exp(-16 * 1.5) of one whose centre is at most a segment away
    order = np.argsort(c, kind="stable")
    cs = c[order]
    for lo in range(0, n, _CHUNK):
        tt = t[lo:lo + _CHUNK]
        i0 = max(int(np.searchsorted(cs, tt.min() - _REACH_S)) - 1, 0)
        i1 = min(int(np.searchsorted(cs, tt.max() + _REACH_S)) + 1, len(cs))
        seg = order[i0:i1]
        dt = tt[:, None] - c[None, seg]
        logd = np.log(alpha[v[seg]])[None, :] - np.where(dt < 0, -o.theta_anticipation_per_s * dt,
                                                         o.theta_carryover_per_s * dt)
        # relative to the frame's strongest segment, so exp() stays in range
        dom = np.exp(logd - logd.max(axis=1, keepdims=True))
        block = np.zeros((len(tt), len(VISEMES)))
        np.add.at(block.T, v[seg], dom.T)
        out[lo:lo + _CHUNK] = block / block.sum(axis=1, keepdims=True)
    closing = [VISEMES.index(name) for name in o.closures if name in VISEMES]
    for k in np.flatnonzero(np.isin(v, closing)):
        hold = max(o.closure_hold_share * d[k], min_hold_s)
        ramp = max(o.closure_ramp_s, 1e-9)
        near = np.flatnonzero(np.abs(t - c[k]) < hold + ramp)
        h = np.clip((hold + ramp - np.abs(t[near] - c[k])) / ramp, 0.0, 1.0)
        w = out[near, v[k]]
        raised = np.maximum(w, h)
        rest = 1.0 - w
        scale = np.divide(1.0 - raised, rest, out=np.zeros(len(near)), where=rest > 1e-12)
        out[near] *= scale[:, None]
        out[near, v[k]] = raised
    return out


def viseme_fields(weights: np.ndarray) -> np.ndarray:
    """(n, 15) weights -> (n, 3) int64 FAP 1 fields (select1, select2, blend 0..63): the two
    heaviest visemes and blend = round(63 * W1 / (W1 + W2)); ties keep the lower id."""
    w = np.asarray(weights, dtype=np.float64)
    order = np.argsort(-w, axis=1, kind="stable")
    rows = np.arange(len(w))
    w1, w2 = w[rows, order[:, 0]], w[rows, order[:, 1]]
    tot = w1 + w2
    blend = np.rint(63.0 * np.divide(w1, tot, out=np.ones_like(w1), where=tot > 0))
    return np.stack([order[:, 0], order[:, 1], blend], axis=1).astype(np.int64)


def viseme_amplitudes(fields: np.ndarray) -> np.ndarray:
    """(n, 3) FAP 1 fields -> (n, 15) amplitude 0..63 each viseme's table receives
    (select1 gets blend, select2 gets 63 - blend, summed when both select the same)."""
    f = np.asarray(fields, dtype=np.int64).reshape(-1, 3)
    out = np.zeros((len(f), len(VISEMES)))
    rows = np.arange(len(f))
    np.add.at(out, (rows, f[:, 0]), f[:, 2])
    np.add.at(out, (rows, f[:, 1]), 63 - f[:, 2])
    return out
