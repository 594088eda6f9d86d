"""``headforge build`` from photos whose cameras.json is not their camera's: an InputError (the
real entry point prints it as one line, exit status 2) naming the photo and the fix, and no
model folder (fitting.photo.checks.check_board)."""

import json
import shutil

from typer.testing import CliRunner

from headmodel.errors import InputError
from headmodel.resources import package_data_dir
from pipeline.cli import app

EXAMPLE = package_data_dir("pipeline", "data", "examples", "example")


def _photo_subject(root, focal_scale: float):
    shutil.copytree(EXAMPLE / "photos", root / "photos")
    (root / "subject.toml").write_text('name = "photos"\n\n[neutral]\n'
                                       'photos = { front = "photos/front.jpg", side = "photos/side.jpg" }\n'
                                       'cameras = "photos/cameras.json"\n')
    cams = root / "photos" / "cameras.json"
    data = json.loads(cams.read_text())
    for c in data["cameras"].values():
        c["K"][0][0] *= focal_scale
        c["K"][1][1] *= focal_scale
    cams.write_text(json.dumps(data))
    return root


def test_a_cameras_json_of_another_zoom_is_refused_before_the_fit(tmp_path):
    """Focal lengths stated 30 % long: the example's board corners sit 0.74 px off (at most
    0.5; its own cameras.json fits them to under 0.25, docs/photo_study.md "Camera model")."""
    subject = _photo_subject(tmp_path / "subject", 1.3)
    r = CliRunner().invoke(app, ["build", str(subject), "-o", str(tmp_path / "model")], catch_exceptions=True)
    assert isinstance(r.exception, InputError), r.output
    msg = str(r.exception)
    assert "\n" not in msg and msg.startswith("front.jpg: ") and "off the camera model" in msg, msg
    assert "leave cameras.json out" in msg
    assert not (tmp_path / "model").exists()
