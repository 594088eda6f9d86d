"""Every parser meets mutated valid files: only InputError (one line, exit 2) may come out,
never another exception.  ``make fuzz`` (HYPOTHESIS_PROFILE=long) runs FUZZ_CASES cases per
parser and prints the counts; ``make test`` a few dozen."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from headmodel.errors import InputError

from helpers.play_cases import jaw_stream, tiny_model

LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"
FUZZ_CASES = 10_000 if LONG else 40
COUNTS: dict[str, int] = {}
COUNTS_FILE = Path(os.environ.get("HEADFORGE_FUZZ_COUNTS", "out/fuzz_counts.json"))

_fuzz = settings(max_examples=FUZZ_CASES, deadline=None, derandomize=not LONG,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                        HealthCheck.filter_too_much, HealthCheck.data_too_large])


@pytest.fixture(scope="module", autouse=True)
def _report_counts(request):
    yield
    if not COUNTS:
        return
    rep = request.config.pluginmanager.get_plugin("terminalreporter")
    line = "fuzz cases per parser: " + ", ".join(f"{k} {v}" for k, v in sorted(COUNTS.items()))
    if rep is not None:
        rep.write_line(line)
    if LONG:
        COUNTS_FILE.parent.mkdir(parents=True, exist_ok=True)
        COUNTS_FILE.write_text(json.dumps(COUNTS, indent=1, sort_keys=True) + "\n")


# -- seeds: small valid files of each format -------------------------------------------------

def _mesh():
    from headmodel.formats.meshdata import MeshData

    P = np.array([[0, 0, 0], [10, 0, 0], [0, 10, 0], [0, 0, 10.5]], float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return MeshData(P, F)


@pytest.fixture(scope="module")
def seeds(tmp_path_factory) -> dict[str, bytes]:
    from headmodel import adt as adt_mod
    from headmodel.fdt import write_fdt
    from headmodel.formats import obj, off, ply, stl, vrml97
    from pipeline.commands_build import DEMO_SCRIPT

    d = tmp_path_factory.mktemp("seeds")
    m = _mesh()
    ply.write(d / "b.ply", m)
    ply.write(d / "a.ply", m, binary=False)
    obj.write(d / "m.obj", m)
    off.write(d / "m.off", m)
    stl.write(d / "m.stl", m)
    model = tiny_model(d / "model")
    scene = vrml97.read(model / "tiny.wrl")
    adt = adt_mod.read(model / "tiny.adt")
    write_fdt(adt, scene, d / "tiny.fdt.wrl")
    jaw_stream(d / "jaw.fap")
    out = {k: (d / f).read_bytes() for k, f in (("ply", "b.ply"), ("ply_ascii", "a.ply"), ("obj", "m.obj"),
                                                ("off", "m.off"), ("stl", "m.stl"), ("fdt", "tiny.fdt.wrl"),
                                                ("fap", "jaw.fap"))}
    out["vrml"] = (model / "tiny.wrl").read_bytes()
    out["adt"] = (model / "tiny.adt").read_bytes()
    out["script"] = DEMO_SCRIPT.encode()
    out["manifest"] = MANIFEST.encode()
    return out


MANIFEST = """\
name = "alice"
units = "cm"
temporal = "t.adt"
[neutral]
scan = "scan/neutral.ply"
landmarks = "scan/landmarks.json"
board = { squares_x = 5, squares_y = 7, square_mm = 30.0, marker_mm = 22.0, dictionary = "DICT_4X4_50" }
[[capture]]
file = "captures/open_jaw_512.obj"
fap = "open_jaw"
value = 512
[[capture]]
file = "captures/joy.ply"
expression = "joy"
value = 40
"""
_MANIFEST_FILES = ("scan/neutral.ply", "scan/landmarks.json", "captures/open_jaw_512.obj", "captures/joy.ply", "t.adt")

# what a person's editor or a broken exporter puts in: digits, signs, separators, keywords
_BITS = [b"0", b"1", b"-1", b".", b"e", b"-", b"+", b" ", b"\n", b"\r\n", b",", b"#", b"[", b"]", b"{", b"}",
         b'"', b"=", b"nan", b"inf", b"1e999", b"0x1F", b"\x00", b"\xff", b"f ", b"v ", b"vertex", b"face",
         b"MIAP", b"FAPU", b"end_header", b"element", b"property", b"DEF", b"USE", b"99999999999"]

_edits = st.lists(st.tuples(st.floats(0, 1), st.integers(0, 12),
                            st.one_of(st.sampled_from(_BITS), st.binary(max_size=6))), min_size=1, max_size=5)


def _mutate(seed: bytes, edits) -> bytes:
    b = seed
    for where, cut, insert in edits:
        pos = int(where * len(b))
        b = b[:pos] + insert + b[pos + cut:]
    return b


def _only_input_errors(parser: str, call) -> None:
    COUNTS[parser] = COUNTS.get(parser, 0) + 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            call()
        except InputError:
            pass


def _file_case(tmp_path_factory, name: str, data: bytes) -> Path:
    d = tmp_path_factory.getbasetemp() / "fuzzcase"
    d.mkdir(exist_ok=True)
    p = d / name
    p.write_bytes(data)
    return p


@pytest.mark.parametrize("parser, seed, name", [("ply", "ply", "x.ply"), ("ply", "ply_ascii", "x.ply"),
                                                ("obj", "obj", "x.obj"), ("off", "off", "x.off"),
                                                ("stl", "stl", "x.stl")])
def test_fuzz_mesh_readers(tmp_path_factory, seeds, parser, seed, name):
    from headmodel.formats import read_mesh

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        p = _file_case(tmp_path_factory, name, _mutate(seeds[seed], edits))
        _only_input_errors(parser, lambda: read_mesh(p))

    run()


def test_fuzz_vrml(seeds):
    from headmodel.formats import vrml97

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        text = _mutate(seeds["vrml"], edits).decode("utf-8", "replace")
        _only_input_errors("vrml", lambda: vrml97.parse(text, "x.wrl"))

    run()


def test_fuzz_adt(seeds):
    from headmodel import adt as adt_mod

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        text = _mutate(seeds["adt"], edits).decode("utf-8", "replace")
        _only_input_errors("adt", lambda: adt_mod.parse(text, "x.adt"))

    run()


def test_fuzz_fdt(seeds):
    from headmodel.fdt import parse_fdt

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        text = _mutate(seeds["fdt"], edits).decode("utf-8", "replace")
        _only_input_errors("fdt", lambda: parse_fdt(text, "x.fdt.wrl"))

    run()


def test_fuzz_fap(seeds):
    from headmodel.formats import fap

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        text = _mutate(seeds["fap"], edits).decode("utf-8", "replace")
        _only_input_errors("fap", lambda: fap.parse(text, path="x.fap"))

    run()


def test_fuzz_script(seeds):
    from pipeline.script import parse_script, script_warnings

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        text = _mutate(seeds["script"], edits).decode("utf-8", "replace")
        _only_input_errors("script", lambda: script_warnings(parse_script(text, "x.txt"), "x.txt"))

    run()


def test_fuzz_subject_manifest(tmp_path_factory, seeds):
    from subject.manifest import read_manifest

    root = tmp_path_factory.mktemp("subject")
    for f in _MANIFEST_FILES:
        (root / f).parent.mkdir(parents=True, exist_ok=True)
        (root / f).write_bytes(b"x")

    @_fuzz
    @given(edits=_edits)
    def run(edits):
        (root / "subject.toml").write_bytes(_mutate(seeds["manifest"], edits))
        _only_input_errors("subject.toml", lambda: read_manifest(root))

    run()
