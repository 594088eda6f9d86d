"""Phonemes to visemes and the dominance model: pure functions, no speech needed."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from headmodel.coarticulation import (DominanceOptions, viseme_amplitudes, viseme_fields,
                                      viseme_weights)
from headmodel.faps import VISEMES
from headmodel.phoneme_visemes import phoneme_viseme, unknown_symbols
from pipeline.speech.bookmarks import parse_bookmarks, ssml_text
from headmodel.errors import InputError

V = {name: i for i, name in enumerate(VISEMES)}


@pytest.mark.parametrize("symbols, viseme", [
    ("p b m pf", "PP"), ("f v", "FF"), ("θ ð", "TH"), ("t d", "DD"), ("k ɡ ŋ ç x h", "kk"),
    ("tʃ dʒ ʃ ʒ", "CH"), ("s z ts", "SS"), ("n l əl", "nn"), ("ɹ ɾ ʁ", "RR"),
    ("a aɪ aʊ ɑː ʌ", "aa"), ("e eɪ ɛ ə ɜː", "E"), ("i iː ɪ j", "ih"), ("ɔ ɒ oʊ øː œ", "oh"),
    ("u uː ʊ w y ʏ", "ou")])
def test_phoneme_table(symbols, viseme):
    for s in symbols.split():
        assert phoneme_viseme(s) == V[viseme], s
        assert phoneme_viseme("ˈ" + s) == V[viseme]


def test_pauses_and_unknown_symbols():
    assert phoneme_viseme("") == 0 and phoneme_viseme("  ") == 0
    assert phoneme_viseme("☃") == V["E"]
    assert unknown_symbols(["p", "☃", "a", "☃"]) == ["☃"]


def _segments(rng, n):
    vis = rng.integers(0, len(VISEMES), n)
    dur = rng.uniform(0.03, 0.15, n)
    starts = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    return vis, starts, dur


@given(st.integers(0, 10_000), st.integers(1, 25))
def test_weights_are_a_partition_of_one(seed, n):
    vis, starts, dur = _segments(np.random.default_rng(seed), n)
    t = np.linspace(-0.2, starts[-1] + dur[-1] + 0.2, 120)
    w = viseme_weights(vis, starts, dur, t)
    assert w.shape == (120, 15) and (w >= 0).all()
    assert np.allclose(w.sum(axis=1), 1.0)


@given(st.integers(0, 10_000), st.integers(2, 25))
def test_each_segment_share_peaks_at_its_centre(seed, n):
    """With shared rates a segment's dominance share is largest at its centre: sampled
    finely, its viseme's weight there is at least the weight anywhere within its own span
    (segments of a viseme that occurs once, no closure forcing)."""
    vis, starts, dur = _segments(np.random.default_rng(seed), n)
    opts = DominanceOptions(closures=())
    for k in range(n):
        if (vis == vis[k]).sum() > 1:
            continue
        c = starts[k] + dur[k] / 2
        t = np.linspace(starts[k], starts[k] + dur[k], 41)
        w = viseme_weights(vis, starts, dur, np.append(t, c), options=opts)[:, vis[k]]
        assert w[-1] >= w[:-1].max() - 1e-12


def test_coarticulation_blends_and_anticipates():
    """aa - ou - aa: the rounding starts before the ou segment (anticipation) and the weights
    change smoothly (no frame-to-frame jump above 0.35 at 100 fps)."""
    vis = [V["aa"], V["ou"], V["aa"]]
    starts, dur = [0.0, 0.2, 0.3], [0.2, 0.1, 0.2]
    t = np.arange(0, 0.5, 0.01)
    w = viseme_weights(vis, starts, dur, t)
    assert w[np.searchsorted(t, 0.17), V["ou"]] > 0.15           # before ou starts
    assert np.abs(np.diff(w, axis=0)).max() < 0.35


def test_closure_reaches_its_target_at_the_frame_nearest_its_centre():
    vis = [V["aa"], V["PP"], V["aa"]]
    starts, dur = [0.0, 0.2, 0.23], [0.2, 0.03, 0.2]
    fps = 25.0
    t = np.arange(0, 0.45, 1 / fps)
    w = viseme_weights(vis, starts, dur, t, min_hold_s=0.5 / fps + 1e-6)
    i = int(round(0.215 * fps))
    assert w[i, V["PP"]] == 1.0
    free = viseme_weights(vis, starts, dur, t, options=DominanceOptions(closures=()))
    assert free[i, V["PP"]] < 0.9                            # the forcing matters


def test_fap1_fields_follow_the_mpeg4_blend():
    w = np.zeros((3, 15))
    w[0, [V["aa"], V["E"]]] = [0.75, 0.25]
    w[1, [V["PP"]]] = 1.0
    w[2, [V["ou"], V["oh"], V["ih"]]] = [0.5, 0.3, 0.2]
    f = viseme_fields(w)
    assert f[0].tolist() == [V["aa"], V["E"], 47]
    assert f[1, 0] == V["PP"] and f[1, 2] == 63
    assert f[2, :2].tolist() == [V["ou"], V["oh"]] and f[2, 2] == round(63 * 0.5 / 0.8)
    amp = viseme_amplitudes(f)
    assert np.allclose(amp.sum(axis=1), 63)
    assert amp[0, V["aa"]] == 47 and amp[0, V["E"]] == 16


def test_bookmarks_reuse_the_script_grammar():
    text = "Hi <joy 0.5 for 2 s> there <blink> <nod 0.1> <turn 0.2> <sadness>."
    spoken, marks = parse_bookmarks(text)
    assert spoken.split() == ["Hi", "there", "."]
    assert [m.statement.split()[0] for m in marks] == ["joy", "blink", "nod", "turn", "sadness"]
    ssml = ssml_text("a & b <blink>", parse_bookmarks("a & b <blink>")[1])
    assert "&amp;" in ssml and '<mark name="b6"/>' in ssml
    with pytest.raises(InputError, match="intensity must be in 0..1"):
        parse_bookmarks("x <joy 3 for 1 s>")


def test_long_speech_in_chunks_equals_the_dense_model():
    """Frames are weighed in chunks against nearby segments only; over 2048 frames (three
    chunks) and 1200 segments the result equals the dense formula to 1e-9."""
    vis, starts, dur = _segments(np.random.default_rng(7), 1200)
    t = np.arange(0, starts[-1] + dur[-1], 1 / 25)
    assert len(t) > 2048
    o = DominanceOptions(closures=())
    w = viseme_weights(vis, starts, dur, t, options=o)
    c = starts + dur / 2
    dt = t[:, None] - c[None, :]
    alpha = np.array([o.alpha[name] for name in VISEMES])
    dom = alpha[vis][None, :] * np.exp(np.where(dt < 0, o.theta_anticipation_per_s * dt,
                                                -o.theta_carryover_per_s * dt))
    ref = np.zeros_like(w)
    for s in range(len(vis)):
        ref[:, vis[s]] += dom[:, s]
    ref /= ref.sum(axis=1, keepdims=True)
    assert np.abs(w - ref).max() < 1e-9
