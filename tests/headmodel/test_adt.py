"""The ADT text format: parsing, exact round trips, errors naming the line, validation."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.adt_cases import DESIGN_EXAMPLE, adts, hand_adt, small_scene
from hypothesis import given
from hypothesis import strategies as st

from headmodel import adt as A
from headmodel.adt import ADT, MeshTable, ParameterTable, TemporalBlock, TransformTable
from headmodel.errors import InputError
from headmodel.temporal import TemporalParameters


def test_design_example_parses_to_the_numbers_written():
    a = A.parse(DESIGN_EXAMPLE)
    assert a.fapu == {"ES0": 69.2, "IRISD0": 11.9, "ENS0": 31.0, "MNS0": 22.4, "MW0": 51.3}
    (m,) = a.table(6).meshes
    assert m.node == "Face" and m.borders.tolist() == [-1000, 0, 1000] and m.vertices.tolist() == [50, 51]
    assert m.displacements.shape == (2, 2, 3)
    assert m.displacements[0].tolist() == [[-1, 0, 0], [1, 0, 0]]
    (t,) = a.table("yaw_l_eyeball").transforms
    assert (t.node, t.field, t.neutral.tolist(), t.direction) == ("LeftEyeX", "rotation", [0, -1, 0, 0], None)
    assert a.tables[0].name == "stretch_l_cornerlip"


def test_dumps_is_short_and_parses_back_equal():
    a = A.parse(DESIGN_EXAMPLE)
    text = A.dumps(a)
    assert "vertex 50 -1 0 0 1 0 0\n" in text and "ENS0 31 " in text
    assert text.startswith(A.HEADER + "\n")
    assert A.parse(text) == a


def test_hand_adt_round_trip_and_lookup():
    a = hand_adt()
    b = A.parse(A.dumps(a))
    assert b == a
    assert b.table(1, "aa").meshes[0].vertices.tolist() == [3]
    assert b.table("joy").fap == 2 and b.table("viseme_oh").name == "oh"
    assert b.table("open_jaw").fap == 3 and b.table(4) is None and b.table(2, "anger") is None
    assert b.temporal_block("blink").get("interval") == ["3.8", "0.45"]
    assert b.fapu_scale(6) == 2.0 and b.fapu_scale(23) == 1e-5 and b.fapu_scale(1) == 1.0


@given(adts())
def test_round_trip_exact(a):
    assert A.parse(A.dumps(a)) == a


def test_round_trip_awkward_floats_bit_exact():
    d = np.array([[[1 / 3, -0.0, 1e-300], [5e-324, 1e22, -123456.789]]])
    a = ADT(hand_adt().fapu, [ParameterTable(4, "", [MeshTable("Face", [-7, 0, 9], [5], d)])])
    b = A.parse(A.dumps(a))
    assert b == a
    assert np.signbit(b.tables[0].meshes[0].displacements[0, 0, 1])


def test_write_is_atomic_and_reads_back(tmp_path):
    path = tmp_path / "m.adt"
    A.write(hand_adt(), path)
    assert A.read(path) == hand_adt()
    assert [p.name for p in tmp_path.iterdir()] == ["m.adt"]


def test_comments_remarks_case_and_spacing_are_ignored():
    text = DESIGN_EXAMPLE.replace("neutral value: 0 -1 0 0", "Neutral  Value (axis, then angle):  0 -1 0 (rad) 0")
    text = text.replace("interval borders:", "interval   borders (FAP units):") + "# trailing comment\n"
    assert A.parse(text) == A.parse(DESIGN_EXAMPLE)


def test_temporal_blocks_grammar_and_temporal_module():
    text = DESIGN_EXAMPLE + """
TEMPORAL expression joy
onset: 0.40 ease_in_out        # seconds, curve shape
# a comment line does not end the block
climax: 0.92 0.05
TEMPORAL blink
interval: 3.8 0.45

TEMPORAL mouth_closure
visemes: PP FF
expressions:
"""
    a = A.parse(text)
    assert [(b.kind, b.name) for b in a.temporal] == [("expression", "joy"), ("blink", ""), ("mouth_closure", "")]
    assert a.temporal[0].fields == [("onset", ["0.40", "ease_in_out"]), ("climax", ["0.92", "0.05"])]
    assert a.temporal[2].get("expressions") == []
    tp = TemporalParameters.from_blocks(a.temporal)
    assert tp.expression("joy").climax_level == 0.92 and tp.blink.interval_median_s == 3.8
    assert tp.mouth_closure.visemes == ("PP", "FF")
    # the temporal module's own blocks go through the writer unchanged
    blocks = [TemporalBlock(*b) for b in tp.to_blocks()]
    b = A.parse(A.dumps(ADT(a.fapu, [], blocks)))
    assert TemporalParameters.from_blocks(b.temporal) == tp


def test_a_temporal_block_ends_at_a_blank_line():
    text = DESIGN_EXAMPLE + "TEMPORAL head\nnod: 0.3\n\nturn: 0.5\n"
    with pytest.raises(InputError, match=r"^m.adt:17: unknown statement 'turn:'"):
        A.parse(text, path="m.adt")


def _lines(text: str) -> list[str]:
    return text.split("\n")


def _replace_line(text: str, no: int, new: str) -> str:
    lines = _lines(text)
    lines[no - 1] = new
    return "\n".join(lines)


@pytest.mark.parametrize("no, new, message", [
    (1, "#AnimationDefinitionTables V2.0 utf8", r":1: expected the header line"),
    (6, "interval borders: -1000 1000", r":6: exactly one interval border must be 0 \(found 0\)"),
    (6, "interval borders: 0 -1000 1000", r":6: .*strictly increasing \(0 then -1000\)"),
    (6, "interval borders: -1000 0 0 1000", r":6: exactly one interval border must be 0 \(found 2\)"),
    (6, "interval borders: -1000 0 1000.5", r":6: interval borders must be integers .*'1000.5'"),
    (6, "interval borders: 0", r":6: need at least two interval borders"),
    (8, "vertex 50 -1 0 0 1 0", r":8: vertex line needs an index and 6 numbers \(2 intervals.*got 6 values"),
    (8, "vertex -50 -1 0 0 1 0 0", r":8: vertex index must be a non-negative integer"),
    (8, "vertex 50 -1 0 0 1 x 0", r":8: displacement: expected a number, got 'x'"),
    (8, "vertex 50 -1 0 0 1 nan 0", r":8: displacement: numbers must be finite"),
    (9, "vertex 50 -1 0 0 1 0 0", r":9: vertex 50 listed twice"),
    (4, "MIAP 69 foo", r":4: bad FAP number '69' \(expected 1..68\)"),
    (4, "MIAP x", r":4: bad FAP number 'x'"),
    (4, "MIAP 6 open_jaw", r":4: MIAP 6 is stretch_l_cornerlip, not open_jaw"),
    (4, "MIAP 1", r":4: MIAP 1 needs a viseme name"),
    (4, "MIAP 1 zz", r":4: unknown viseme 'zz'"),
    (2, "FAPU ES0 69.2 IRISD0 11.9 ENS0 31.0 MNS0 22.4", r":2: FAPU line lacks MW0"),
    (2, "FAPU ES0 69.2 IRISD0 11.9 ENS0 31.0 MNS0 22.4 MW0 -1", r":2: FAPU MW0 must be > 0"),
    (2, "FAPU ES0 69.2 IRISD0 11.9 ENS0 31.0 MNS0 22.4 XX0 1", r":2: unknown FAPU 'XX0'"),
    (2, "", r": no FAPU line"),
    (5, "Mesh: Face", r":5: unknown statement 'mesh:'"),
    (5, "IndexedFaceSet: Face Jaw", r":5: expected 'IndexedFaceSet: NODE'"),
    (7, "displacement:", r":7: unknown statement 'displacement:'"),
    (7, "displacements: 1 2", r":7: expected one bare 'displacements:'"),
    (7, "", r":8: vertex line before 'displacements:'"),
    (12, "Transform: LeftEyeX spin", r":12: expected 'Transform: NODE FIELD'"),
    (13, "neutral value: 0 -1 0", r":13: rotation neutral value needs 4 numbers"),
    (13, "neutral value: 0 0 0 1", r":13: rotation axis must not be 0 0 0"),
    (13, "direction: 0 1 0", r":13: a rotation's direction is one number"),
    (13, "", r":12: Transform 'LeftEyeX' rotation: missing 'neutral value:'"),
    (13, "neutral value: (0 -1 0 0", r":13: unbalanced parenthesis"),
    (5, "interval borders: 0 1", r":5: interval borders: outside a mesh block"),
])
def test_errors_name_the_line_and_what_was_expected(no, new, message):
    with pytest.raises(InputError, match=message):
        A.parse(_replace_line(DESIGN_EXAMPLE, no, new), path="m.adt")


def test_structural_errors():
    base = DESIGN_EXAMPLE
    with pytest.raises(InputError, match=r":10: second table for MIAP 6 stretch_l_cornerlip"):
        A.parse(_replace_line(base, 10, "MIAP 6 stretch_l_corner"), path="m.adt")
    with pytest.raises(InputError, match=r"IndexedFaceSet 'Face' already has a block in MIAP 6"):
        A.parse(base.replace("vertex 51 -1 0 0 1 0 0", "IndexedFaceSet: Face"))
    with pytest.raises(InputError, match=r"m.adt:6: IndexedFaceSet: outside a table"):
        A.parse(base.replace("MIAP 6 stretch_l_cornerlip", "TEMPORAL x\n"), path="m.adt")
    with pytest.raises(InputError, match=r"second FAPU line"):
        A.parse(base + base.split("\n")[1] + "\n")
    with pytest.raises(InputError, match=r"translation: missing 'direction:'"):
        A.parse(base.replace("LeftEyeX rotation", "Jaw translation").replace("0 -1 0 0  ", "0 0 0  "))
    with pytest.raises(InputError, match=r"TEMPORAL blink: key 'a' given twice"):
        A.parse(base + "TEMPORAL blink\na: 1\na: 2\n")


def test_read_errors(tmp_path):
    with pytest.raises(InputError, match="cannot read ADT file"):
        A.read(tmp_path / "missing.adt")
    bad = tmp_path / "latin1.adt"
    bad.write_bytes(DESIGN_EXAMPLE.encode() + b"# caf\xe9\n")
    with pytest.raises(InputError, match=r"latin1.adt: ADT file is not UTF-8"):
        A.read(bad)


def test_validate_names_the_table_and_node():
    scene = small_scene()
    A.validate(hand_adt(), scene)
    bad_node = ADT(hand_adt().fapu, [ParameterTable(3, "", [MeshTable("Lips", [0, 1], [0], [[[1, 0, 0]]])])])
    with pytest.raises(InputError, match=r"MIAP 3 open_jaw: no IndexedFaceSet DEF 'Lips'"):
        A.validate(bad_node, scene)
    wrong_type = ADT(hand_adt().fapu, [ParameterTable(1, "aa", [MeshTable("Jaw", [0, 1], [0], [[[1, 0, 0]]])])])
    with pytest.raises(InputError, match=r"MIAP 1 aa: no IndexedFaceSet DEF 'Jaw'"):
        A.validate(wrong_type, scene)
    too_far = ADT(hand_adt().fapu, [ParameterTable(3, "", [MeshTable("Teeth", [0, 1], [0, 3], np.zeros((2, 1, 3)))])])
    with pytest.raises(InputError, match=r"IndexedFaceSet 'Teeth' has 3 points, the table indexes vertex 3"):
        A.validate(too_far, scene)
    not_transform = ADT(hand_adt().fapu, [ParameterTable(23, "", [], [TransformTable("Face", "rotation", [0, 1, 0, 0])])])
    with pytest.raises(InputError, match=r"MIAP 23 yaw_l_eyeball: no Transform DEF 'Face'"):
        A.validate(not_transform, scene)
    clash = ADT(hand_adt().fapu, [ParameterTable(14, "", [], [TransformTable("Jaw", "translation", [0, 0, 0], [0, 0, 1])]),
                                  ParameterTable(15, "", [], [TransformTable("Jaw", "translation", [0, 1, 0], [1, 0, 0])])])
    with pytest.raises(InputError, match=r"MIAP 15 shift_jaw: Transform 'Jaw' translation neutral value differs "
                                         r"from the one in MIAP 14 thrust_jaw"):
        A.validate(clash, scene)


def test_large_table_round_trip_is_fast():
    import time
    rng = np.random.default_rng(0)
    d = rng.normal(size=(20_000, 2, 3))   # 120k numbers
    a = ADT(hand_adt().fapu, [ParameterTable(5, "", [MeshTable("Face", [-100, 0, 100], np.arange(20_000), d)])])
    t0 = time.perf_counter()
    assert A.parse(A.dumps(a)) == a
    assert time.perf_counter() - t0 < 5.0


# -- fuzzing: any text, and mutations of valid files, end in an ADT or an InputError ------------
_VALID = A.dumps(hand_adt())
_PIECES = ["MIAP", "1", "2", "6", "-1", "0", "vertex", ":", "#", "(", ")", "\n", " ", "\n\n", "FAPU", "TEMPORAL",
           "IndexedFaceSet:", "Transform:", "interval borders:", "displacements:", "neutral value:", "direction:",
           "rotation", "scale", "1e999", "nan", "aa", "joy", "Face", "\t", "\r", "\u2028", "\x00", "é", "9" * 30]


def _parse_or_input_error(text: str) -> None:
    try:
        result = A.parse(text)
    except InputError:
        return
    assert isinstance(result, ADT)
    assert A.parse(A.dumps(result)) == result


@given(st.text(alphabet=st.sampled_from(sorted(set(_VALID + "()#\t\r-.e")))), st.booleans())
def test_fuzz_random_text(body, with_header):
    _parse_or_input_error((A.HEADER + "\n" if with_header else "") + body)


@given(st.lists(st.tuples(st.integers(0, len(_VALID)), st.integers(0, 12), st.sampled_from(_PIECES)), max_size=6))
def test_fuzz_mutations_of_a_valid_file(edits):
    text = _VALID
    for pos, cut, piece in edits:
        text = text[:pos] + piece + text[pos + cut:]
    _parse_or_input_error(text)


@given(st.permutations(_VALID.split("\n")[1:]), st.integers(0, 60))
def test_fuzz_shuffled_lines(lines, keep):
    _parse_or_input_error(A.HEADER + "\n" + "\n".join(lines[:keep]))
