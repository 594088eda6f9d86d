"""Text with bookmarks -> speech and this model's FAP stream, frame-aligned to the audio.

The pipeline of the second seed paper's Figure 13: espeak-ng parses the text into timed
phonemes and speaks them (:mod:`pipeline.speech.espeak`); the phonemes become visemes
(:mod:`headmodel.phoneme_visemes`) blended by the dominance model
(:mod:`headmodel.coarticulation`) into FAP 1; the bookmarks become script events at their
spoken times (:mod:`pipeline.speech.bookmarks`), played in the model's own timing with its
own blinks and nods (:mod:`pipeline.script_stream`); and closures win: while a closure
viseme is spoken, every expression that would keep this model's lips open is held back.

Frame i shows time i / fps.  The stream has ``ceil((D + TAIL_S) * fps) + 1`` frames for D
seconds of speech (the tail lets a last expression or nod play out), and the audio is padded
with silence to exactly that many frame periods, so video and audio end together.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from headmodel.coarticulation import DominanceOptions, viseme_amplitudes, viseme_fields, viseme_weights
from headmodel.errors import InputError
from headmodel.faps import VISEMES
from headmodel.formats.fap import FAPStream
from headmodel.phoneme_visemes import phoneme_visemes
from headmodel.temporal import TemporalParameters
from pipeline.script import MAX_FPS, MAX_SCRIPT_S, Script
from pipeline.script_stream import script_to_stream
from pipeline.speech.bookmarks import bookmark_script, parse_bookmarks, ssml_text
from pipeline.speech.espeak import Speech, VoiceOptions, synthesize

__all__ = ["TalkOptions", "Talk", "talk", "speech_visemes", "OWN_NOD_RAD", "OWN_NOD_PAUSE_S", "TAIL_S"]

# silence after the speech, so an expression's offset or a nod at the last word plays out
TAIL_S = 0.5
# the model's own nods: a small one at each phrase boundary (a pause inside the text)
OWN_NOD_RAD = 0.05
OWN_NOD_PAUSE_S = 0.15


@dataclass(frozen=True)
class TalkOptions:
    """voice : espeak-ng voice and rate; fps : frame rate; seed : the model's own random
    behaviour (blink times); own_blinks / own_nods : the model's own behaviour between the
    bookmarks; dominance : the coarticulation model."""

    voice: VoiceOptions = VoiceOptions()
    fps: float = 25.0
    seed: int = 0
    own_blinks: bool = True
    own_nods: bool = True
    dominance: DominanceOptions = field(default_factory=DominanceOptions)


@dataclass(frozen=True)
class Talk:
    """speech : the audio (padded to the stream's length) and its phonemes; stream : the FAP
    stream; weights : (n, 15) coarticulated viseme weights per frame; visemes : viseme id per
    phoneme of ``speech.phonemes``; script : the bookmarks and own behaviour as events;
    held_back : the expressions the closure rule holds back."""

    text: str
    speech: Speech
    stream: FAPStream
    weights: np.ndarray
    visemes: tuple[int, ...]
    script: Script
    held_back: tuple[str, ...]


def speech_visemes(speech: Speech, t: np.ndarray, *, dominance: DominanceOptions,
                   min_hold_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(visemes per phoneme (S,), weights (n, 15)) of a Speech at frame times t (n,)."""
    vis = np.array(phoneme_visemes(p.symbol for p in speech.phonemes), dtype=np.int64)
    starts = np.array([p.start_s for p in speech.phonemes])
    durs = np.array([p.duration_s for p in speech.phonemes])
    return vis, viseme_weights(vis, starts, durs, t, options=dominance, min_hold_s=min_hold_s)


def talk(text: str, temporal: TemporalParameters, *, options: TalkOptions = TalkOptions(),
         name: str = "HeadForge", held_back: tuple[str, ...] = (), path=None) -> Talk:
    """Speak ``text`` (with bookmarks) for a model of ``temporal`` behaviour.

    held_back : expressions the closure rule holds back besides the model's own list
    (:func:`pipeline.speech.lips.lip_opening_expressions` measures them on the model).
    InputError for bad bookmarks, an empty text, a bad voice or rate, or speech longer
    than the script limit.
    """
    if not 0 < options.fps <= MAX_FPS:
        raise InputError(f"--fps must be in (0, {MAX_FPS:g}], got {options.fps:g}")
    spoken, marks = parse_bookmarks(text, path)
    if not any(ch.isalnum() for ch in spoken):
        raise InputError("there is no text to speak (only bookmarks or punctuation)", path=path)
    speech = synthesize(ssml_text(text, marks), options=options.voice, ssml=True)
    if speech.duration_s + 1.0 > MAX_SCRIPT_S:
        raise InputError(f"the speech lasts {speech.duration_s:.0f} s, more than the maximum "
                         f"{MAX_SCRIPT_S:g} s of a stream; split the text", path=path)
    closures = tuple(v for v in temporal.mouth_closure.visemes if v in VISEMES)
    dominance = dataclasses.replace(options.dominance, closures=closures)
    script = bookmark_script(marks, speech.marks, speech.duration_s + TAIL_S, options.fps,
                             extra=_own_behaviour(speech, options), path=path)
    n = int(np.ceil(script.end_s() * options.fps)) + 1
    t = np.arange(n) / options.fps
    # just over half a frame: the frame nearest a closure's centre is always fully closed
    vis, weights = speech_visemes(speech, t, dominance=dominance, min_hold_s=0.5 / options.fps + 1e-6)
    fields = viseme_fields(weights)
    amp = viseme_amplitudes(fields)
    closure_w = amp[:, [VISEMES.index(v) for v in closures]].sum(axis=1) / 63.0
    track = (np.concatenate([fields, np.zeros((n, 1), dtype=np.int64)], axis=1), np.clip(closure_w, 0, 1))
    mc = temporal.mouth_closure
    held = tuple(dict.fromkeys(tuple(mc.expressions) + tuple(held_back)))
    temporal = dataclasses.replace(temporal, mouth_closure=dataclasses.replace(mc, expressions=held))
    stream = script_to_stream(script, temporal, seed=options.seed, name=name, viseme_track=track)
    if stream.n_frames != n:
        raise RuntimeError(f"stream of {stream.n_frames} frames for {n} frame times")
    return Talk(spoken, _padded(speech, n / options.fps), stream, weights, tuple(int(v) for v in vis),
                script, held)


def _own_behaviour(speech: Speech, options: TalkOptions) -> list[str]:
    """Script statements for the model's own blinks and nods."""
    out = ["blinks"] if options.own_blinks else []
    if options.own_nods:
        ph = speech.phonemes
        for k, p in enumerate(ph[1:-1], start=1):
            if p.symbol == "" and p.duration_s >= OWN_NOD_PAUSE_S:
                out.append(f"nod {OWN_NOD_RAD!r} at {max(p.start_s - 0.1, 0.0)!r} s")
    return out


def _padded(speech: Speech, length_s: float) -> Speech:
    n = int(round(length_s * speech.sample_rate))
    samples = np.zeros(n, dtype=np.int16)
    samples[:min(n, len(speech.samples))] = speech.samples[:n]
    return dataclasses.replace(speech, samples=samples)
