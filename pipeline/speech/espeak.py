"""Speech with its timing from espeak-ng's library (libespeak-ng1), through ctypes.

Why the library and not the command line: ``espeak-ng -x`` / ``--ipa`` print phonemes
without times and ``--pho`` needs mbrola; the library reports, with the audio it
synthesizes, one ``espeakEVENT_PHONEME`` event per phoneme whose ``sample`` field is the
phoneme's first sample in that very audio (and ``espeakEVENT_MARK`` events for SSML
``<mark/>`` elements, which carry the bookmarks).  So start times are exact by
construction, and a phoneme's duration is the distance to the next event.  With
``espeakINITIALIZE_PHONEME_IPA`` the phoneme names come as IPA, one symbol set for every
language (:mod:`headmodel.phoneme_visemes` maps it to visemes); an empty name is a pause.

The library keeps global state (one voice, one callback), so calls are serialized by a lock.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading
import wave
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_path
from headmodel.errors import InputError

__all__ = ["Phoneme", "Speech", "VoiceOptions", "synthesize", "write_wav", "read_wav",
           "espeak_available", "RATE_RANGE_WPM"]

# espeak-ng's own limits for espeakRATE (words per minute); outside them it clamps silently
RATE_RANGE_WPM = (80, 450)

_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INIT_PHONEME_EVENTS, _INIT_PHONEME_IPA, _INIT_DONT_EXIT = 0x0001, 0x0002, 0x8000
_EVENT_END_LIST, _EVENT_WORD, _EVENT_MARK, _EVENT_PHONEME = 0, 1, 3, 7
_POS_CHARACTER = 1
_CHARS_UTF8, _SSML = 0x01, 0x10
_RATE_PARAM = 1
_LOCK = threading.Lock()


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    # speak_lib.h espeak_EVENT
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint),
                ("text_position", ctypes.c_int), ("length", ctypes.c_int),
                ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EventId)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int,
                             ctypes.POINTER(_Event))


@dataclass(frozen=True)
class Phoneme:
    """One phoneme of the synthesized audio: IPA symbol ('' = pause), start and length in s."""

    symbol: str
    start_s: float
    duration_s: float

    @property
    def centre_s(self) -> float:
        return self.start_s + 0.5 * self.duration_s


@dataclass(frozen=True)
class Speech:
    """samples : (N,) int16 mono at ``sample_rate``; phonemes cover [0, N / sample_rate)
    without gaps; marks : {SSML mark name: time s}; words : ((text position, start s), ...)
    with 1-based character positions in the synthesized text."""

    samples: np.ndarray
    sample_rate: int
    phonemes: tuple[Phoneme, ...]
    marks: dict
    words: tuple[tuple[int, float], ...]

    @property
    def duration_s(self) -> float:
        return len(self.samples) / self.sample_rate


@dataclass(frozen=True)
class VoiceOptions:
    """voice : an espeak-ng voice or language name (``en``, ``en-us``, ``de``, ...);
    rate_wpm : speaking rate in words per minute, within :data:`RATE_RANGE_WPM`."""

    voice: str = "en"
    rate_wpm: int = 175


@lru_cache(maxsize=1)
def _library():
    """(ctypes library, sample rate); None when libespeak-ng is not installed."""
    name = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        return None
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int,
                                 ctypes.c_uint, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p]
    rate = lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 0, None,
                                 _INIT_PHONEME_EVENTS | _INIT_PHONEME_IPA | _INIT_DONT_EXIT)
    if rate <= 0:
        return None
    return lib, int(rate)


def espeak_available() -> bool:
    """Whether libespeak-ng can be loaded and initialized (``make setup`` installs it)."""
    return _library() is not None


def synthesize(text: str, *, options: VoiceOptions = VoiceOptions(), ssml: bool = False) -> Speech:
    """Speak ``text`` (UTF-8; SSML when ``ssml``) with espeak-ng: the audio and its phonemes.

    InputError for an unknown voice, a rate outside :data:`RATE_RANGE_WPM` or a missing
    library.  Consecutive pauses are merged into one; zero-length phonemes are dropped.
    """
    lo, hi = RATE_RANGE_WPM
    if not lo <= int(options.rate_wpm) <= hi:
        raise InputError(f"--rate must be {lo}..{hi} words per minute, got {options.rate_wpm}")
    found = _library()
    if found is None:
        raise InputError("espeak-ng's library (libespeak-ng1) is not installed; run `make setup` "
                         "or `apt-get install espeak-ng`")
    lib, rate = found
    chunks: list[np.ndarray] = []
    events: list[tuple[int, int, object]] = []      # (type, sample, payload)

    def on_synth(wav, n, ev) -> int:
        if wav and n > 0:
            chunks.append(np.ctypeslib.as_array(wav, shape=(n,)).copy())
        i = 0
        while ev[i].type != _EVENT_END_LIST:
            e = ev[i]
            if e.type == _EVENT_PHONEME:
                events.append((e.type, e.sample, bytes(e.id.string).split(b"\0", 1)[0]))
            elif e.type == _EVENT_MARK:
                events.append((e.type, e.sample, e.id.name))
            elif e.type == _EVENT_WORD:
                events.append((e.type, e.sample, e.text_position))
            i += 1
        return 0

    callback = _CALLBACK(on_synth)          # kept alive for the whole synthesis
    data = text.encode("utf-8") + b"\0"
    with _LOCK:
        if lib.espeak_SetVoiceByName(options.voice.encode("utf-8")) != 0:
            raise InputError(f"unknown espeak-ng voice {options.voice!r} (see `espeak-ng --voices`)")
        lib.espeak_SetParameter(_RATE_PARAM, int(options.rate_wpm), 0)
        lib.espeak_SetSynthCallback(callback)
        flags = _CHARS_UTF8 | (_SSML if ssml else 0)
        err = lib.espeak_Synth(data, len(data), 0, _POS_CHARACTER, 0, flags, None, None)
        lib.espeak_Synchronize()
        lib.espeak_SetSynthCallback(None)
    if err != 0:
        raise InputError(f"espeak-ng could not synthesize the text (error {err})")
    samples = np.concatenate(chunks) if chunks else np.zeros(0, dtype=np.int16)
    return _assemble(samples.astype(np.int16), rate, events)


def _assemble(samples: np.ndarray, rate: int, events) -> Speech:
    n = len(samples)
    starts, symbols = [], []
    for kind, sample, payload in events:
        if kind == _EVENT_PHONEME:
            symbol = payload.decode("utf-8", "replace").strip()
            if symbols and symbol == "" and symbols[-1] == "":
                continue                    # a pause followed by a pause is one pause
            starts.append(min(max(int(sample), 0), n))
            symbols.append(symbol)
    bounds = starts + [n]
    phonemes = []
    if starts and starts[0] > 0:
        phonemes.append(Phoneme("", 0.0, starts[0] / rate))
    for k, symbol in enumerate(symbols):
        a, b = bounds[k], bounds[k + 1]
        if b > a:
            phonemes.append(Phoneme(symbol, a / rate, (b - a) / rate))
    marks = {(p.decode("utf-8") if isinstance(p, bytes) else str(p)): s / rate
             for kind, s, p in events if kind == _EVENT_MARK}
    words = tuple((int(p), s / rate) for kind, s, p in events if kind == _EVENT_WORD)
    return Speech(samples, rate, tuple(phonemes), marks, words)


def write_wav(speech_or_samples, path: str | Path, sample_rate: int | None = None) -> None:
    """16-bit mono PCM wav, written atomically; a Speech or (N,) int16 samples + rate."""
    if isinstance(speech_or_samples, Speech):
        samples, sample_rate = speech_or_samples.samples, speech_or_samples.sample_rate
    else:
        samples = np.asarray(speech_or_samples)
    with atomic_path(path, suffix=".wav") as tmp:
        with wave.open(str(tmp), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(int(sample_rate))
            w.writeframes(np.asarray(samples, dtype="<i2").tobytes())


def read_wav(path: str | Path) -> tuple[np.ndarray, int]:
    """(N,) int16 samples and the rate of a 16-bit mono wav; InputError otherwise."""
    try:
        with wave.open(str(path), "rb") as w:
            if w.getsampwidth() != 2 or w.getnchannels() != 1:
                raise InputError("expected a 16-bit mono wav", path=path)
            return np.frombuffer(w.readframes(w.getnframes()), dtype="<i2"), w.getframerate()
    except (OSError, wave.Error, EOFError) as e:
        raise InputError(f"cannot read wav ({e})", path=path) from None
