"""VRML 97 numbers follow the grammar exactly (Annex A): a malformed number is an error at
its own line and column, never read as two numbers, and every error's line is the line of
the bad token, anywhere in a real model."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from headmodel.errors import InputError
from headmodel.formats import vrml97
from headmodel.resources import generic_head_dir

GENERIC_WRL = generic_head_dir() / "generic_head.wrl"
H = "#VRML V2.0 utf8\n"
SHAPE = H + "Shape { geometry IndexedFaceSet { coord Coordinate { point [\n0 0 0,\n1 0 0,\n{p} 1 0 ] }\n" \
            "coordIndex [ 0 1 2 -1 ] } }\n"

MALFORMED = ["-34.92.4138", "1.2.3", "1e", "1e+", "1-2", "3x", "--1", "+-1", "1..2", "0x", ".e5", "1.5e2.1",
             "2+", "7e5e5"]


@pytest.mark.parametrize("bad", MALFORMED)
def test_malformed_number_in_a_bulk_array_is_an_error_at_its_place(bad):
    with pytest.raises(InputError) as e:
        vrml97.parse(SHAPE.replace("{p}", bad), "f.wrl")
    assert (e.value.line, e.value.column) == (5, 1), str(e.value)
    assert re.search(r"f\.wrl:5:1: malformed number", str(e.value))
    assert repr(bad) in str(e.value)


@pytest.mark.parametrize("bad", ["1.2.3", "1e", "4-5"])
def test_malformed_number_in_a_single_field_is_an_error(bad):
    text = H + f"Transform {{\n  translation 1 2 {bad}\n}}\n"
    with pytest.raises(InputError, match=r"f\.wrl:3:19: malformed number"):
        vrml97.parse(text, "f.wrl")


def test_malformed_index_in_coord_index():
    text = SHAPE.replace("{p}", "0").replace("coordIndex [ 0 1 2 -1 ]", "coordIndex [ 0 1 2-1 ]")
    with pytest.raises(InputError, match=r"f\.wrl:6:18: malformed number '2-1'"):
        vrml97.parse(text, "f.wrl")


@pytest.mark.parametrize("good", ["1.", "+.5", "-.5e-3", "1.e5", "5E+05", "-0", "0.25"])
def test_every_form_of_the_grammar_still_reads(good):
    pts = next(iter(vrml97.parse(SHAPE.replace("{p}", good), "f.wrl").meshes().values())).points
    assert pts[2, 0] == pytest.approx(float(good))


def test_numbers_end_at_brackets_commas_and_comments():
    text = SHAPE.replace("{p}", "2,").replace("1 0 ] }", "1 0#c\n]}")
    pts = next(iter(vrml97.parse(text, "f.wrl").meshes().values())).points
    assert pts.tolist() == [[0, 0, 0], [1, 0, 0], [2, 1, 0]]


# -- the property: corrupt one number token of the real generic head, expect its line ---------

_TEXT: list = []


def _generic_text() -> str:
    """The generic head's VRML (read once; not a fixture, so a failing example does not
    print the whole file)."""
    if not GENERIC_WRL.is_file():
        pytest.skip("data/generic_head/generic_head.wrl missing (make generic-head)")
    if not _TEXT:
        _TEXT.append(GENERIC_WRL.read_text())
    return _TEXT[0]


_NUM = re.compile(r"(?<![^\s,\[\]{}])[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?![^\s,\[\]{}#])")


def _corrupt(number: str, how: int) -> str:
    """A malformed variant of a well-formed number token."""
    return [number + ".4.1", number + "e", number + "-1", number + "x", "--" + number.lstrip("+-"),
            number + ".."][how]


_lines = settings(max_examples=min(settings().max_examples, 40) if settings().max_examples < 1000 else 400)


@_lines
@given(where=st.floats(0, 1, exclude_max=True), how=st.integers(0, 5))
def test_a_corrupted_token_anywhere_in_a_real_model_is_named_at_its_line(where, how):
    generic_text = _generic_text()
    starts = _number_starts(generic_text)
    m = starts[int(where * len(starts))]
    bad = _corrupt(m.group(), how)
    text = generic_text[:m.start()] + bad + generic_text[m.end():]
    line = generic_text.count("\n", 0, m.start()) + 1
    col = m.start() - generic_text.rfind("\n", 0, m.start())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError) as e:
            vrml97.parse(text, "generic_head.wrl")
    assert (e.value.line, e.value.column) == (line, col), f"{bad!r} at {line}:{col}: {e.value}"


_STARTS: dict = {}


def _number_starts(text: str) -> list:
    key = id(text)
    if key not in _STARTS:
        # not the numbers of comments and strings (the header's "2.0", WorldInfo's text)
        spoken = [i for i, ln in enumerate(text.split("\n"), start=1) if "#" in ln or '"' in ln]
        _STARTS[key] = [m for m in _NUM.finditer(text) if text.count("\n", 0, m.start()) + 1 not in spoken]
    return _STARTS[key]
