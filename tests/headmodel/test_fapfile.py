"""ASCII .fap files: the three dialects, the missing-value policies, errors, round trip, fuzz."""

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from headmodel.errors import InputError
from headmodel.formats import fap
from headmodel.formats.fap import FAPFileWarning, FAPStream


def mask_line(faps, n=68, sep=" "):
    return sep.join("1" if k in faps else "0" for k in range(1, n + 1))


def write_bytes(tmp_path, text, name="t.fap"):
    p = tmp_path / name
    p.write_bytes(text.encode("latin-1"))
    return p


def xface_text():
    # FAP 3 open_jaw and 19 close_t_l_eyelid; frame 1 sends only 19; CRLF, Windows path name
    return "\r\n".join([
        r"2.1 C:\Users\x\TempFile 25 3",
        mask_line({3, 19}), "0 512 -100",
        mask_line({19}), "1 300",
        mask_line({1, 2, 3}), "2 10 12 32 0 1 40 0 0 0 0 700",
    ]) + "\r\n"


def test_xface_dialect_crlf_and_windows_name(tmp_path):
    s = fap.read(write_bytes(tmp_path, xface_text()))
    assert (s.version, s.name, s.fps, s.n_frames) == ("2.1", r"C:\Users\x\TempFile", 25.0, 3)
    assert s.values[:, 2].tolist() == [512, 512, 700]          # held in frame 1
    assert s.values[:, 18].tolist() == [-100, 300, 300]        # held in frame 2
    assert s.mask[:, 2].tolist() == [True, False, True]
    assert s.viseme[2].tolist() == [10, 12, 32, 0]
    assert s.expression[2].tolist() == [1, 40, 0, 0, 0, 0]
    assert np.isnan(s.values[:, :2]).all()
    assert s.frame_numbers.tolist() == [0, 1, 2]


@pytest.mark.parametrize("missing, jaw, lid", [
    ("hold", [512, 512, 700], [-100, 300, 300]),
    ("default", [512, 0, 700], [-100, 300, 0]),
    ("zero", [512, 0, 700], [-100, 300, 0]),
    ("nan", [512, np.nan, 700], [-100, 300, np.nan]),
])
def test_missing_policies(tmp_path, missing, jaw, lid):
    s = fap.read(write_bytes(tmp_path, xface_text()), missing=missing)
    np.testing.assert_array_equal(s.values[:, 2], jaw)
    np.testing.assert_array_equal(s.values[:, 18], lid)


def test_hold_keeps_viseme_selection_but_not_the_def_flag(tmp_path):
    text = "\n".join(["2.1 v 25 2", mask_line({1}), "0 10 0 63 1", mask_line(set()), "1"])
    s = fap.read(write_bytes(tmp_path, text))
    assert s.viseme.tolist() == [[10, 0, 63, 1], [10, 0, 63, 0]]
    s = fap.read(write_bytes(tmp_path, text), missing="zero")
    assert s.viseme[1].tolist() == [0, 0, 0, 0]


def test_greta_dialect_69_mask_spaces_in_name(tmp_path):
    text = "\n".join([
        "2.1 AU Interpolation_1111.fap 25 2",
        mask_line({19, 20, 21, 22}, 69) + " ", "0 10 20 30 40 ",
        # 69th entry set: its value is skipped; FAP 1 and 2 as one int each (Greta style)
        mask_line({1, 2, 3, 69}, 69), "1 11 4 500 77",
    ]) + "\n"
    s = fap.read(write_bytes(tmp_path, text))
    assert s.name == "AU Interpolation_1111.fap"
    assert s.values[0, 18:22].tolist() == [10, 20, 30, 40]
    assert s.values[1, 2] == 500
    assert s.viseme[1].tolist() == [11, 0, 63, 0]
    assert s.expression[1].tolist() == [4, 63, 0, 0, 0, 0]


def test_greta_69_mask_with_xface_fields_is_read_by_count(tmp_path):
    text = "\n".join(["2.1 g 25 1", mask_line({1, 3}, 69), "0 5 6 20 0 250"])
    s = fap.read(write_bytes(tmp_path, text))
    assert s.viseme[0].tolist() == [5, 6, 20, 0] and s.values[0, 2] == 250


def test_vreng_20_tabs_values_are_not_divided(tmp_path):
    low = list(range(3, 69))
    vals = "\t".join(str(10 * k) for k in low)
    text = "\n".join(["2.0 jag 5 2", mask_line(set(low)), f"0\t{vals}", mask_line(set(low)),
                      f"1\t{vals}"])
    s = fap.read(write_bytes(tmp_path, text))
    assert s.version == "2.0" and s.fps == 5.0
    assert s.values[1, 47] == 480                          # head_pitch as written, not /20
    np.testing.assert_array_equal(s.values[0, 2:], 10 * np.arange(3, 69))


def test_comments_blank_lines_and_trailing_spaces(tmp_path):
    text = "\n".join(["# made by hand", "", "2.1 c 10 1  # header", "  ",
                      mask_line({3}) + "   ", "# between", "0 100 # jaw", ""])
    s = fap.read(write_bytes(tmp_path, text))
    assert s.values[0, 2] == 100 and s.name == "c"


def test_name_with_hash_inside_a_token(tmp_path):
    s = fap.read(write_bytes(tmp_path, "2.1 take#2 25 0\n"))
    assert s.name == "take#2" and s.n_frames == 0


def test_frame_gaps_are_frames_that_send_nothing(tmp_path):
    text = "\n".join(["2.1 g 25 2", mask_line({3}), "5 100", mask_line({3}), "8 400"])
    s = fap.read(write_bytes(tmp_path, text))
    assert s.first_frame == 5 and s.n_frames == 4
    assert s.values[:, 2].tolist() == [100, 100, 100, 400]
    assert s.mask[:, 2].tolist() == [True, False, False, True]


def test_frame_count_mismatch_is_a_warning(tmp_path):
    p = write_bytes(tmp_path, "\n".join(["2.1 w 25 5", mask_line({3}), "0 1"]))
    with pytest.warns(FAPFileWarning, match="header says 5 frames, the file holds 1"):
        s = fap.read(p)
    assert s.n_frames == 1


def test_latin1_name(tmp_path):
    p = tmp_path / "l.fap"
    p.write_bytes(b"2.1 caf\xe9 25 0\n")
    assert fap.read(p).name == "café"


# -- errors name the line --------------------------------------------------------------------
BAD = [
    ("", 1, "empty FAP file"),
    ("2.1 x 25\n", 1, "header"),
    ("3.1 x 25 1\n", 1, "BAP"),
    ("2.1 x fast 1\n", 1, "frame rate"),
    ("2.1 x 25 -1\n", 1, "frame count"),
    ("2.1 x 0 1\n", 1, "frame rate"),
    ("2.1 x 25 1\n" + mask_line({3}, 67) + "\n0 1\n", 2, "68 entries"),
    ("2.1 x 25 1\n" + mask_line({3}).replace("1", "2") + "\n0 1\n", 2, "0 or 1"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\n", 2, "ends after a mask line"),
    ("2.1 x 25 1\n# c\n" + mask_line({3, 4}) + "\n0 1\n", 4, "expected 2 values"),
    ("2.1 x 25 1\n" + mask_line({1}) + "\n0 1\n", 3, "FAP 1 takes 4"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\n0 abc\n", 3, "expected a number, got 'abc'"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\n0 nan\n", 3, "expected a number"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\n0 1e999\n", 3, "finite"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\nzero 1\n", 3, "frame number"),
    ("2.1 x 25 1\n" + mask_line({3}) + "\n99999999999999999999 1\n", 3, "frame number"),
    ("2.1 x 25 1\n" + mask_line({1}) + "\n0 40 0 0 0\n", 3, "viseme_select1 must be an integer 0..31"),
    ("2.1 x 25 1\n" + mask_line({2}) + "\n0 1 64 0 0 0 0\n", 3, "expression_intensity1"),
    ("2.1 x 25 2\n" + mask_line({3}) + "\n4 1\n" + mask_line({3}) + "\n2 1\n", 5, "must increase"),
    ("2.1 x 25 2\n" + mask_line({3}) + "\n4 1\n" + mask_line({3}) + "\n4 1\n", 5, "must increase"),
    ("2.1 x 25 2\n" + mask_line({3}) + "\n0 1\n" + mask_line({3}) + "\n999999 1\n", 5, "longer than"),
    # a 68-entry mask never means Greta's single ints
    ("2.1 x 25 1\n" + mask_line({1, 3}) + "\n0 1 2\n", 3, "expected 5 values"),
]


@pytest.mark.parametrize("text, line, what", BAD)
def test_malformed_streams_name_the_line(tmp_path, text, line, what):
    p = write_bytes(tmp_path, text)
    with pytest.raises(InputError, match=what) as e:
        fap.read(p)
    assert e.value.line == line and e.value.path == p
    assert str(e.value).startswith(f"{p}:{line}")


def test_missing_file_and_bad_policy(tmp_path):
    with pytest.raises(InputError, match="not found"):
        fap.read(tmp_path / "nope.fap")
    with pytest.raises(InputError, match="missing must be one of"):
        fap.parse("2.1 x 25 0\n", missing="interpolate")


# -- writing ----------------------------------------------------------------------------------
def random_stream(rng, n=6):
    values = np.where(rng.random((n, 68)) < 0.5, np.nan, rng.integers(-2000, 2000, (n, 68)))
    viseme = np.stack([rng.integers(0, 15, n), rng.integers(0, 15, n), rng.integers(0, 64, n),
                       rng.integers(0, 2, n)], axis=1)
    expression = np.stack([rng.integers(0, 7, n), rng.integers(0, 64, n), rng.integers(0, 7, n),
                           rng.integers(0, 64, n), rng.integers(0, 2, n), rng.integers(0, 2, n)], axis=1)
    mask = ~np.isnan(values)
    mask[:, :2] = rng.random((n, 2)) < 0.5
    viseme[~mask[:, 0]] = 0
    expression[~mask[:, 1]] = 0
    return FAPStream(12.5, "rt", "2.1", values, viseme, expression, mask)


def test_round_trip_exact(tmp_path):
    s = random_stream(np.random.default_rng(1))
    fap.write(s, tmp_path / "rt.fap")
    assert fap.read(tmp_path / "rt.fap", missing="nan") == s


def test_round_trip_of_a_held_stream_keeps_the_values(tmp_path):
    s = fap.read(write_bytes(tmp_path, xface_text()))
    fap.write(s, tmp_path / "out.fap")
    s2 = fap.read(tmp_path / "out.fap")
    np.testing.assert_array_equal(s2.values, s.values)
    assert np.array_equal(s2.viseme, s.viseme) and np.array_equal(s2.expression, s.expression)


def test_writer_is_interoperable(tmp_path):
    s = FAPStream.empty(3, fps=25, name="my take #1")
    s.values[:, 2] = [0.4, 100.6, -3]
    s.first_frame = 7
    text = fap.format_stream(s)
    lines = text.split("\n")
    assert "\r" not in text and text.endswith("\n")
    assert lines[0] == "2.1 my_take__1 25 3"
    assert all(len(lines[i].split()) == 68 for i in (1, 3, 5))
    assert [lines[i].split()[0] for i in (2, 4, 6)] == ["0", "1", "2"]
    assert lines[2:7:2] == ["0 0", "1 101", "2 -3"]
    assert fap.parse(text).values[:, 2].tolist() == [0, 101, -3]


def test_2_0_stream_is_written_as_2_1(tmp_path):
    s = fap.parse("2.0 j 5 1\n" + mask_line({3}) + "\n0 573\n")
    assert fap.format_stream(s).startswith("2.1 j 5 1\n")


def test_write_is_atomic(tmp_path, monkeypatch):
    target = tmp_path / "a.fap"
    fap.write(FAPStream.empty(1), target)
    before = target.read_text()
    monkeypatch.setattr(fap, "format_stream", lambda s: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError):
        fap.write(FAPStream.empty(2), target)
    assert target.read_text() == before and sorted(p.name for p in tmp_path.iterdir()) == ["a.fap"]


def test_stream_validation():
    with pytest.raises(ValueError, match=r"\(N, 68\)"):
        FAPStream(25, "x", "2.1", np.zeros((2, 67)))
    with pytest.raises(ValueError, match="BIFS bounds"):
        FAPStream(25, "x", "2.1", np.zeros((1, 68)), viseme=[[40, 0, 0, 0]])
    with pytest.raises(ValueError, match="fps"):
        FAPStream(0, "x", "2.1", np.zeros((1, 68)))


# -- fuzz: only InputError escapes -------------------------------------------------------------
TOKENS = st.sampled_from(["0", "1", "2", "-3", "2.1", "2.0", "3.1", "25", "x", "#", "1e5", "\t",
                          " ", "\r\n", "\n", "\r", "nan", "99999", "1.5"])
VALID = xface_text()


@given(st.lists(TOKENS, max_size=200))
def test_fuzz_token_soup(tokens):
    _parse_or_input_error(" ".join(tokens))


@given(st.integers(0, len(VALID)), st.integers(0, 40), st.text(max_size=8))
def test_fuzz_mutated_valid_file(pos, cut, insert):
    _parse_or_input_error(VALID[:pos] + insert + VALID[pos + cut:])


@given(st.binary(max_size=300))
def test_fuzz_bytes(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("fz") / "f.fap"
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FAPFileWarning)
        try:
            fap.read(p)
        except InputError:
            pass


def _parse_or_input_error(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FAPFileWarning)
        try:
            s = fap.parse(text)
        except InputError:
            return
    assert s.values.shape == (s.n_frames, 68)
    assert not np.isnan(s.values[:, 2:]).any()


def test_default_mask_sends_given_viseme_and_expression():
    vis = np.array([[10, 0, 63, 0], [0, 0, 0, 0]])
    s = FAPStream(25, "x", "2.1", np.full((2, 68), np.nan), viseme=vis)
    assert s.mask[:, 0].all() and not s.mask[:, 1].any()
    assert fap.parse(fap.format_stream(s)).viseme.tolist() == vis.tolist()
