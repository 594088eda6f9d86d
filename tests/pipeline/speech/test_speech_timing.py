"""espeak-ng speech and its phoneme timing: checked against the audio itself, in English
and German, and the lip sync of the stream built on it (>= 20 sentences, two languages)."""


import numpy as np
import pytest

from helpers.speech_sentences import CORPUS

from headmodel.coarticulation import viseme_amplitudes
from headmodel.errors import InputError
from headmodel.phoneme_visemes import phoneme_viseme
from headmodel.temporal import TemporalParameters
from pipeline.speech.espeak import VoiceOptions, espeak_available, synthesize
from pipeline.speech.talk import TalkOptions, talk

pytestmark = pytest.mark.skipif(not espeak_available(), reason="libespeak-ng1 is not installed "
                                "(make setup installs espeak-ng)")
# how far a segment's dominance reaches: the anticipation rate 16/s leaves 15 % after 0.12 s
REACH_S = 0.12
VOWELS = {phoneme_viseme(s) for s in "a e i o u".split()}


def _rms(x):
    return float(np.sqrt(np.mean(np.asarray(x, dtype=np.float64) ** 2))) if len(x) else 0.0


@pytest.fixture(scope="module")
def corpus():
    return [(lang, s, synthesize(s, options=VoiceOptions(lang))) for lang, s in CORPUS]


def test_corpus_is_two_languages_and_twenty_sentences():
    assert len(CORPUS) >= 20 and {lang for lang, _ in CORPUS} == {"en", "de"}


def test_phonemes_tile_the_audio(corpus):
    for _, _, sp in corpus:
        starts = np.array([p.start_s for p in sp.phonemes])
        ends = starts + np.array([p.duration_s for p in sp.phonemes])
        assert starts[0] == 0.0 and np.allclose(starts[1:], ends[:-1])
        assert ends[-1] == pytest.approx(sp.duration_s)
        assert len(sp.samples) > 0.5 * sp.sample_rate


def test_pauses_are_silent_and_vowels_are_loud(corpus):
    """The phoneme boundaries are the audio's: inside a pause (>= 50 ms, trimmed by 10 ms
    each side) the energy is a small share of the sentence's; every long vowel is loud.
    Measured: pause/speech RMS at most ~0.003, vowel/speech at least ~0.25 over the corpus."""
    pause_share, vowel_share = [], []
    for _, _, sp in corpus:
        x, sr = sp.samples, sp.sample_rate
        speech_rms = _rms(x[np.abs(x) > 0])
        for p in sp.phonemes:
            a, b = int((p.start_s + 0.01) * sr), int((p.start_s + p.duration_s - 0.01) * sr)
            if p.symbol == "" and p.duration_s >= 0.05:
                pause_share.append(_rms(x[a:b]) / speech_rms)
            elif phoneme_viseme(p.symbol) in VOWELS and p.duration_s >= 0.06:
                vowel_share.append(_rms(x[a:b]) / speech_rms)
    assert len(pause_share) >= 8 and len(vowel_share) >= 100
    assert max(pause_share) < 0.03          # 10x margin over the measured worst
    assert min(vowel_share) > 0.08          # 3x margin


def test_speech_starts_where_the_first_phoneme_starts(corpus):
    """The first sample above 2 % of full scale lies within 15 ms of the first spoken
    phoneme's start (measured within 10 ms over the corpus)."""
    for _, s, sp in corpus:
        first = next(p for p in sp.phonemes if p.symbol)
        loud = np.flatnonzero(np.abs(sp.samples.astype(np.int32)) > 0.02 * 32768)
        assert abs(loud[0] / sp.sample_rate - first.start_s) < 0.015, s


def test_voices_and_rate():
    en = synthesize("Ich sehe zwei Zebras.", options=VoiceOptions("en"))
    de = synthesize("Ich sehe zwei Zebras.", options=VoiceOptions("de"))
    assert [p.symbol for p in en.phonemes] != [p.symbol for p in de.phonemes]
    assert "ts" in {p.symbol for p in de.phonemes}           # German z
    slow = synthesize("The rain in Spain stays mainly in the plain.", options=VoiceOptions("en", 100))
    fast = synthesize("The rain in Spain stays mainly in the plain.", options=VoiceOptions("en", 300))
    assert slow.duration_s > 1.8 * fast.duration_s


@pytest.mark.parametrize("options, what", [(VoiceOptions("xx-nonsense"), "unknown espeak-ng voice"),
                                           (VoiceOptions("en", 20), "--rate must be"),
                                           (VoiceOptions("en", 900), "--rate must be")])
def test_bad_voice_or_rate(options, what):
    with pytest.raises(InputError, match=what):
        synthesize("hello", options=options)


def test_marks_time_the_next_word():
    sp = synthesize('<speak>one two <mark name="m"/> three</speak>', ssml=True)
    words = [t for _, t in sp.words]
    assert sp.marks["m"] == pytest.approx(words[2], abs=0.03)


def test_visemes_peak_within_one_frame_of_their_phoneme_centre(corpus):
    """Lip sync on the stream as sent (FAP 1 fields): each phoneme's viseme has a local
    maximum of its amplitude within one frame of the phoneme's centre from espeak-ng's timing.
    Phonemes with another of the same viseme within REACH_S share one hump with it and
    are not counted; a
    phoneme whose viseme is not among the two sent in the frames around its centre (one
    shorter than a frame between stronger ones) may be at most 1 % (measured 0.3 %); audio
    and stream lengths agree to a sample."""
    fps = 25.0
    checked, unsent = 0, 0
    for lang, s, _ in corpus:
        tk = talk(s, TemporalParameters(), options=TalkOptions(voice=VoiceOptions(lang), fps=fps))
        assert abs(tk.stream.n_frames / fps - len(tk.speech.samples) / tk.speech.sample_rate) < 1e-3
        amp = viseme_amplitudes(tk.stream.viseme[:, :3])
        vis = np.array(tk.visemes)
        centres = np.array([p.centre_s for p in tk.speech.phonemes])
        for k, (p, v) in enumerate(zip(tk.speech.phonemes, vis)):
            same = (vis == v) & (np.abs(centres - p.centre_s) <= REACH_S)
            if v == 0 or same.sum() > 1:
                continue
            a = np.concatenate([[-1.0], amp[:, v], [-1.0]])      # frame k is a[k + 1]
            near = np.arange(int(np.floor(p.centre_s * fps)) - 1, int(np.ceil(p.centre_s * fps)) + 2)
            near = near[(near >= 0) & (near < len(amp)) & (np.abs(near / fps - p.centre_s) <= 1 / fps + 1e-9)]
            j = near + 1
            if a[j].max() <= 0:
                unsent += 1
                continue
            peak = (a[j] >= a[j - 1]) & (a[j] >= a[j + 1]) & (a[j] > 0)
            assert peak.any(), (lang, s, p, a[j.min() - 2:j.max() + 3])
            checked += 1
    print(f"lip sync: {checked} phonemes peak within one frame, {unsent} not sent")
    assert checked >= 500
    assert unsent <= 0.01 * checked
