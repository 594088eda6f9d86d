"""Which .wrl of a model folder is the model: the one with its .adt, the one metrics.json
names, the one named after the folder, the only one; posed heads saved beside it do not count."""

import json
import shutil

import pytest
from typer.testing import CliRunner

from headmodel.errors import InputError
from pipeline.model_dir import model_files, model_wrl
from helpers.play_cases import tiny_model


def _with_posed_heads(d):
    """The user's own heads saved into the model folder (headforge pose -o model/p1.wrl)."""
    for extra in ("p1.wrl", "huge.wrl", "example.fdt.wrl"):
        shutil.copyfile(d / "tiny.wrl", d / extra)
    return d


def test_the_wrl_with_its_adt_is_the_model_among_posed_heads(tmp_path):
    d = _with_posed_heads(tiny_model(tmp_path / "model"))
    assert model_wrl(d) == d / "tiny.wrl"
    assert model_files(d)[2] == "tiny"


def test_show_and_evaluate_find_the_model_among_posed_heads(tmp_path):
    from pipeline.cli import app

    d = _with_posed_heads(tiny_model(tmp_path / "model"))
    r = CliRunner().invoke(app, ["show", str(d), "-o", str(tmp_path / "x.png"), "--size", "32",
                                 "--backend", "numpy"])
    assert r.exit_code == 0, (r.output, r.exception)
    r = CliRunner().invoke(app, ["evaluate", str(d), "--truth", str(tmp_path / "nowhere"), "--no-heatmap"])
    # the model was found: what fails is the (missing) truth folder
    assert isinstance(r.exception, InputError) and "not a truth folder" in str(r.exception), r.exception


def test_metrics_json_names_the_model_when_no_adt_decides(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    for name in ("a.wrl", "b.wrl", "b.fdt.wrl"):
        (d / name).write_text("#VRML V2.0 utf8\n")
    with pytest.raises(InputError, match="several .wrl files"):
        model_wrl(d)
    (d / "metrics.json").write_text(json.dumps({"subject": "b"}))
    assert model_wrl(d) == d / "b.wrl"
    (d / "metrics.json").write_text(json.dumps({"subject": "gone"}))     # names no file here
    with pytest.raises(InputError, match="several .wrl files"):
        model_wrl(d)
    (d / "metrics.json").write_text("{broken")
    with pytest.raises(InputError, match="several .wrl files"):
        model_wrl(d)


def test_metrics_json_picks_among_several_models(tmp_path):
    two = tmp_path / "two"
    tiny_model(two, "a"), tiny_model(two, "b")
    with pytest.raises(InputError, match="several models"):
        model_files(two)
    (two / "metrics.json").write_text(json.dumps({"subject": "b"}))
    assert model_files(two)[2] == "b" and model_wrl(two) == two / "b.wrl"


def test_fdt_export_and_folder_name_rules(tmp_path):
    d = tmp_path / "alice"
    d.mkdir()
    (d / "alice.fdt.wrl").write_text("")
    with pytest.raises(InputError, match="holds no .wrl file"):
        model_wrl(d)
    (d / "other.wrl").write_text("")
    assert model_wrl(d) == d / "other.wrl"              # the only one
    (d / "alice.wrl").write_text("")
    assert model_wrl(d) == d / "alice.wrl"              # named after the folder
    with pytest.raises(InputError, match="no such file"):
        model_wrl(tmp_path / "missing")
