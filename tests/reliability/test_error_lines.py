"""Error lines name the file, and the place in it, and say what is wrong in its own words:
NaN is not called infinite, a resized photo is not blamed on the board, an ADT vertex out
of range has its line, a fit's refusal names the scan."""

from __future__ import annotations

import numpy as np
import pytest

from headmodel.errors import InputError, about

from helpers.play_cases import run, tiny_model


def test_nan_coordinates_are_called_nan(tmp_path):
    from headmodel.formats import ply
    from headmodel.formats.meshdata import MeshData

    p = tmp_path / "s.ply"
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    ply.write(p, MeshData(P))
    data = bytearray(p.read_bytes())
    nan = np.array([np.nan], "<f8").tobytes()
    data[-8:] = nan                                    # the last vertex's z
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"s\.ply: PLY vertex coordinates hold NaN values \(1 of 3 vertices, "
                                         r"the first is vertex 2\)"):
        ply.read(p)


def test_a_photo_of_another_size_than_its_camera_is_named(tmp_path):
    from fitting.photo.sizes import check_photo_size

    cams = {"cameras": {"front": {"K": np.eye(3).tolist(), "width": 1600, "height": 1200}}}
    check_photo_size("front", (1200, 1600, 3), "front.jpg", cams)
    with pytest.raises(InputError, match=r"^front\.jpg: the photo is 10 x 10 px, but cameras\.json calibrated the "
                                         r"front camera for 1600 x 1200 px"):
        check_photo_size("front", (10, 10, 3), "front.jpg", cams)
    check_photo_size("side", (10, 10, 3), "side.jpg", cams)          # no size stated: not checked


def test_tiny_photos_are_refused_before_the_board_is_looked_for(tmp_path):
    from fitting.photo.cameras import calibrate_pair
    from subject.manifest import Board

    cams = {"cameras": {v: {"K": [[1000, 0, 5], [0, 1000, 5], [0, 0, 1]], "width": 1600, "height": 1200}
                        for v in ("front", "side")}}
    images = {"front": np.zeros((10, 10, 3), np.uint8), "side": np.zeros((10, 10, 3), np.uint8)}
    with pytest.raises(InputError, match=r"^front\.jpg: the photo is 10 x 10 px"):
        calibrate_pair(images, Board(), cams, {"front": "front.jpg", "side": "side.jpg"})


def test_adt_vertex_out_of_range_names_its_line(tmp_path):
    model = tiny_model(tmp_path / "model")
    adt = model / "tiny.adt"
    lines = adt.read_text().split("\n")
    k = next(i for i, ln in enumerate(lines) if ln.startswith("vertex 12 "))
    lines[k] = lines[k].replace("vertex 12 ", "vertex 4000 ", 1)
    adt.write_text("\n".join(lines))
    r = run("pose", model, "--values", "open_jaw=100", "-o", tmp_path / "p.wrl")
    assert isinstance(r.exception, InputError), r.output
    assert str(r.exception).startswith(f"{adt}:{k + 1}: MIAP 3 open_jaw: IndexedFaceSet 'Face' has 49 points, "
                                       "the table indexes vertex 4000")


def test_errors_without_a_file_are_given_the_one_they_are_about(tmp_path):
    with pytest.raises(InputError, match=r"^scan\.ply: the scan covers only 12% of the face$"):
        with about("scan.ply"):
            raise InputError("the scan covers only 12% of the face")
    with pytest.raises(InputError, match=r"^other\.ply:3: bad$"):
        with about("scan.ply"):
            raise InputError("bad", path="other.ply", line=3)


def _sphere_subject(tmp_path, back_only: bool = False):
    from headmodel.formats import ply
    from headmodel.formats.meshdata import MeshData

    rng = np.random.default_rng(3)
    P = rng.normal(size=(20000, 3))
    P = 100.0 * P / np.linalg.norm(P, axis=1, keepdims=True)
    if back_only:
        P = P[P[:, 2] < -20]                      # the back of a head-sized ball: no face at all
    root = tmp_path / "ball"
    (root / "scan").mkdir(parents=True)
    ply.write(root / "scan" / "neutral.ply", MeshData(P))
    (root / "subject.toml").write_text('name = "ball"\nunits = "mm"\n[neutral]\nscan = "scan/neutral.ply"\n')
    return root


@pytest.mark.parametrize("back_only", [False, True])
def test_a_scan_that_is_no_face_is_refused_naming_the_scan(tmp_path, back_only):
    import subprocess
    import sys

    root = _sphere_subject(tmp_path, back_only)
    p = subprocess.run([sys.executable, "-m", "pipeline", "fit", str(root), "-o", str(tmp_path / "m")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    err = [ln for ln in p.stderr.splitlines() if ln.startswith("headforge: error")]
    assert len(err) == 1 and err[0].startswith(f"headforge: error: {root / 'scan' / 'neutral.ply'}: "), p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "m").exists()
