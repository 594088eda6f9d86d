"""The high-level animation script and its FAP stream through a model's temporal parameters."""

import numpy as np
import pytest

from headmodel.errors import InputError
from headmodel.faps import EXPRESSIONS, VISEMES
from headmodel.formats import fap
from headmodel.temporal import (BlinkTiming, ExpressionTiming, HeadTiming, TemporalParameters,
                                expression_envelope)
from pipeline.script import parse_script
from pipeline.script_stream import FULL_BLINK_IRISD, script_to_stream

SCRIPT = """# a bit of everything
duration 8 s
joy 0.8 from 1.0 s for 5 s; blink at 2.5 s
visemes from 6.0 s: PP 0.4 aa 0.3
nod at 3 s
turn 0.2 at 4
"""
SLOW = TemporalParameters({"joy": ExpressionTiming(1.5, "sine", 0.7, 0.0, 1.2, "linear")},
                          BlinkTiming(2.0, 0.3, 0.3), HeadTiming(0.6, 1.0))


def test_grammar():
    sc = parse_script(SCRIPT)
    assert sc.duration_s == 8 and sc.expressions == [("joy", 0.8, 1.0, 5.0)]
    assert sc.blinks_at == [2.5] and sc.nods == [(3.0, 0.12)] and sc.turns == [(4.0, 0.2)]
    assert sc.visemes == [("PP", 6.0, 0.4), ("aa", 6.4, 0.3)]


@pytest.mark.parametrize("text,msg", [
    ("smile 0.5 from 1 s for 2 s", "unknown expression"),
    ("joy 1.5 from 1 s for 2 s", "intensity must be in 0..1"),
    ("blink at -1 s", "time must be >= 0"),
    ("visemes from 1 s: PP", "pairs of name and seconds"),
    ("visemes from 1 s: XX 0.2", "unknown viseme"),
    ("fps 0", "must be > 0"),
    ("dance", "unknown statement"),
])
def test_errors_name_the_line(text, msg):
    with pytest.raises(InputError, match=msg) as e:
        parse_script("duration 3\n" + text, "s.txt")
    assert "s.txt:2" in str(e.value)


def test_envelope_follows_onset_climax_offset():
    t = np.linspace(0, 10, 1001)
    e = expression_envelope(ExpressionTiming(1.0, "linear", 0.9, 0.0, 2.0, "linear"), t, 2.0, 4.0)
    at = lambda s: e[int(round(s * 100))]
    assert at(1.9) == 0 and at(2.5) == pytest.approx(0.45) and at(4.0) == pytest.approx(0.9)
    assert at(7.0) == pytest.approx(0.45) and at(8.5) == 0


def test_one_script_two_models_two_streams():
    sc = parse_script(SCRIPT)
    a = script_to_stream(sc, TemporalParameters(), seed=1)
    b = script_to_stream(sc, SLOW, seed=1)
    assert a.n_frames == b.n_frames == 201                     # 8 s at 25 fps, both ends
    joy = EXPRESSIONS.index("joy")
    t = lambda s: int(round(s * 25))
    # the default model is at its climax 0.6 s after the start; the slow one is still rising
    assert a.expression[t(1.6), :2].tolist() == [joy, round(63 * 0.8)]
    assert 0 < b.expression[t(1.6), 1] < a.expression[t(1.6), 1]
    # blinks last each model's own duration: 0.15 s vs 0.3 s
    lid_a, lid_b = a.values[:, 18], b.values[:, 18]
    assert lid_a.max() == pytest.approx(FULL_BLINK_IRISD, rel=0.05)
    assert np.count_nonzero(lid_a > 0) < np.count_nonzero(lid_b > 0)
    # the nod peaks after each model's own time constant
    assert np.argmax(a.values[:, 47]) == t(3.35) and np.argmax(b.values[:, 47]) == t(3.6)


def test_mouth_closure_holds_the_smile_back_during_pp():
    sc = parse_script("duration 3\njoy 1.0 from 0 s for 3 s\nvisemes from 1.0 s: PP 0.8 aa 0.8")
    s = script_to_stream(sc, TemporalParameters(), seed=0)
    t = lambda x: int(round(x * 25))
    assert s.viseme[t(1.2), 0] == VISEMES.index("PP")
    assert s.expression[t(1.2), 1] < 5                     # joy opens the mouth: held back
    assert s.expression[t(0.8), 1] == 63 and s.expression[t(2.2), 1] == 63


def test_stream_round_trips_through_a_fap_file(tmp_path):
    s = script_to_stream(parse_script(SCRIPT), TemporalParameters(), seed=3)
    fap.write(s, tmp_path / "s.fap")
    back = fap.read(tmp_path / "s.fap")
    assert back.n_frames == s.n_frames
    assert np.array_equal(back.expression, s.expression) and np.array_equal(back.viseme, s.viseme)
    sent = ~np.isnan(s.values)
    assert np.allclose(back.values[sent], np.rint(s.values[sent]))


def test_animate_plays_a_script_in_the_models_own_timing(tmp_path):
    """`headforge animate MODEL --script S` on the generic head: frames plus the .fap stream."""
    import shutil

    from typer.testing import CliRunner

    from headmodel.generic import generic_dir
    from pipeline.cli import app

    model = tmp_path / "generic_head"
    shutil.copytree(generic_dir(), model)
    (tmp_path / "s.txt").write_text("duration 0.4 s\nfps 10\njoy 1.0 from 0 s for 1 s\n")
    res = CliRunner().invoke(app, ["animate", str(model), "--script", str(tmp_path / "s.txt"),
                                   "-o", str(tmp_path / "frames") + "/", "--size", "48", "--backend", "numpy"])
    assert res.exit_code == 0, res.output
    assert len(list((tmp_path / "frames").glob("frame_*.png"))) == 5
    stream = fap.read(tmp_path / "frames.fap")
    assert stream.n_frames == 5 and stream.expression[-1, 0] == EXPRESSIONS.index("joy")
    res = CliRunner().invoke(app, ["animate", str(model), "-o", str(tmp_path / "x.mp4")])
    assert isinstance(res.exception, InputError) and "exactly one of" in str(res.exception)
