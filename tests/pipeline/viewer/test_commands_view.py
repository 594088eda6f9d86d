"""``headforge view``: the folder it writes, what it refuses, and ``--serve``'s script endpoint.
(The page itself, in Chromium: tests/test_viewer_page.py.)"""

from __future__ import annotations

import base64
import json
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from headmodel import adt as adt_mod
from headmodel.errors import InputError
from headmodel.formats import fap
from headmodel.formats.fap import FAPStream
from headmodel.formats.gltf_read import parse_glb
from headmodel.generic import generic_dir
from pipeline.cli import app
from pipeline.commands_view import script_fap_converter
from pipeline.viewer import PAGE_FILES, ViewerServer

MODEL = generic_dir()
ADT_PATH = MODEL / "generic_head.adt"
HEADFORGE = Path(sys.executable).parent / "headforge"

pytestmark = pytest.mark.skipif(not ADT_PATH.exists(), reason="generic_head.adt is built by `make setup`")


def _js_value(path: Path, name: str):
    text = path.read_text(encoding="utf-8")
    prefix = f"window.{name} = "
    assert text.startswith(prefix) and text.rstrip().endswith(";")
    return json.loads(text[len(prefix):].rstrip().rstrip(";").replace("<\\/", "</"))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    s = FAPStream.empty(5, fps=10.0, name="nod")
    s.values[:, 47] = np.arange(5) * 1000
    fap.write(s, d / "nod.fap")
    (d / "hello.txt").write_text("joy 0.8 from 0.2 s for 0.5 s\nblink at 0.3 s\n")
    out = d / "page"
    r = CliRunner().invoke(app, ["view", str(MODEL), "-o", str(out), "--fap", str(d / "nod.fap"),
                                 "--script", str(d / "hello.txt")])
    assert r.exit_code == 0, r.output
    return d, out


def test_the_folder_holds_the_page_the_glb_and_the_streams(page):
    d, out = page
    assert {p.name for p in out.iterdir()} == set(PAGE_FILES) | {"nod.fap", "hello.fap"}
    model = _js_value(out / "model.js", "HEADFORGE_MODEL")
    doc, _ = parse_glb(base64.b64decode(model["glb"]))[:2]
    face = next(m for m in doc["meshes"] if m["name"] == "Face")
    assert len(face["extras"]["headforge"]["targets"]) == len(face["primitives"][0]["targets"]) > 50
    assert [f["name"] for f in model["meta"]["faps"][:3]] == ["viseme", "expression", "open_jaw"]
    assert len(model["meta"]["featurePoints"]) > 40
    streams = _js_value(out / "streams.js", "HEADFORGE_STREAMS")
    assert streams["nod.fap"] == (d / "nod.fap").read_text()
    assert (out / "nod.fap").read_bytes() == (d / "nod.fap").read_bytes()
    hello = fap.parse(streams["hello.fap"])
    assert hello.n_frames > 10 and hello.expression[:, 1].max() > 40     # joy 0.8 of 63
    html = (out / "index.html").read_text()
    for script in ("model.js", "streams.js", "headforge-viewer.js"):
        assert f'<script src="{script}"></script>' in html
    assert 'type="module"' not in html                  # file:// blocks ES modules


def test_a_rerun_replaces_the_viewer_folder(page, tmp_path):
    d, out = page
    r = CliRunner().invoke(app, ["view", str(MODEL), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert not (out / "nod.fap").exists() and (out / "index.html").is_file()


@pytest.mark.parametrize("case", ["other_folder", "no_output", "bad_fap", "empty_fap", "missing_model", "clash"])
def test_view_refuses_bad_input_before_writing(tmp_path, case):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("keep")
    (tmp_path / "bad.fap").write_text("2.1 x 25 1\n1 0 1\n0 5\n")
    (tmp_path / "empty.fap").write_text("2.1 x 25 0\n")
    (tmp_path / "index.fap").write_text("2.1 x 25 0\n")
    out = tmp_path / "page"
    args = {
        "other_folder": [str(MODEL), "-o", str(tmp_path / "notes")],
        "no_output": [str(MODEL)],
        "bad_fap": [str(MODEL), "-o", str(out), "--fap", str(tmp_path / "bad.fap")],
        "empty_fap": [str(MODEL), "-o", str(out), "--fap", str(tmp_path / "empty.fap")],
        "missing_model": [str(tmp_path / "nope"), "-o", str(out)],
        "clash": [str(MODEL), "-o", str(out), "--fap", str(tmp_path / "bad.fap"), "--fap", str(tmp_path / "bad.fap")],
    }[case]
    r = CliRunner().invoke(app, ["view", *args])
    assert isinstance(r.exception, InputError), (r.output, r.exception)
    assert not out.exists()
    assert (tmp_path / "notes" / "mine.txt").read_text() == "keep"


def test_view_error_is_one_line_and_exit_2(tmp_path):
    p = subprocess.run([str(HEADFORGE), "view", str(MODEL), "-o", str(tmp_path / "p"), "--fap",
                        str(tmp_path / "none.fap")], capture_output=True, text=True)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("headforge: error: ") and "none.fap" in lines[0]


def test_serve_gives_the_page_and_turns_scripts_into_streams(page):
    _, out = page
    convert = script_fap_converter(adt_mod.read(ADT_PATH), "generic_head")
    with ViewerServer(out, script_to_fap=convert) as server:
        with urllib.request.urlopen(server.url, timeout=10) as r:
            assert b"headforge-viewer.js" in r.read()
        req = urllib.request.Request(server.url.replace("index.html", "script"), data=b"surprise 1 from 0 s for 1 s")
        with urllib.request.urlopen(req, timeout=30) as r:
            s = fap.parse(r.read().decode())
        assert s.n_frames >= 25 and s.expression[:, 0].max() == 6        # surprise is expression 6
        bad = urllib.request.Request(server.url.replace("index.html", "script"), data=b"jump at 1 s")
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(bad, timeout=10)
        assert e.value.code == 400 and b"jump" in e.value.read()


def test_serve_command_listens_on_loopback_and_stops(tmp_path):
    p = subprocess.Popen([str(HEADFORGE), "view", str(MODEL), "--serve", "--seconds", "30"],
                         stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in p.stderr:
            if line.startswith("serving "):
                url = line.split()[1]
                break
        assert url and url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200
    finally:
        p.terminate()
        p.wait(timeout=30)


def test_report_embeds_the_viewer(tmp_path):
    from headmodel.formats import vrml97
    from pipeline.viewer.report_embed import report_viewer

    scene, adt = vrml97.read(MODEL / "generic_head.wrl"), adt_mod.read(ADT_PATH)
    html = report_viewer(tmp_path, "generic_head", scene, adt, base_dir=MODEL)
    assert "<iframe src='viewer/index.html'" in html
    assert {p.name for p in (tmp_path / "viewer").iterdir()} == set(PAGE_FILES)
