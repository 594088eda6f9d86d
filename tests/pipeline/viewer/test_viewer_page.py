"""The web viewer in Debian's Chromium (Playwright, SwiftShader WebGL), opened from file://.

The page is written by ``headforge view`` for the generic head; every test reads what a person
sees (canvas pixels) or what the page says it shows (its pose and morph weights), never the
page's own arithmetic alone.  Thresholds: docs/viewer.md has the measured spreads.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from typer.testing import CliRunner

from headmodel.camera import camera_preset
from headmodel.fap_values import FAPValues
from headmodel.feature_points import feature_point_positions, read_feature_points
from headmodel.formats import fap, gltf_read, vrml97
from headmodel.formats.fap import FAPStream
from headmodel.formats.gltf import build_glb
from headmodel.generic import generic_dir
from headmodel.render import scene_camera
from pipeline.cli import app
from pipeline.pose_values import frame_values
from helpers.viewer_browser import launch, open_page, sync_playwright

MODEL = generic_dir()
ADT_PATH = MODEL / "generic_head.adt"
SIZE = 512
N_FRAMES = 20
IOU_MIN = 0.97          # the bar; measured 0.995 (docs/viewer.md)
MOVED_AGREE = 0.8       # of the pixels the pose moves in the Face's outline, the page draws as show

pytestmark = pytest.mark.skipif(not ADT_PATH.exists(), reason="generic_head.adt is built by `make setup`")


def _talk_stream() -> FAPStream:
    """20 frames: the jaw opens, the left lip corner rises, viseme aa and joy fade in."""
    s = FAPStream.empty(N_FRAMES, fps=25.0, name="talk")
    ramp = np.linspace(0.0, 1.0, N_FRAMES)
    s.values[:, 2] = np.round(900 * ramp)            # open_jaw
    s.values[:, 11] = np.round(250 * ramp)           # raise_l_cornerlip (FAP 12)
    s.viseme = np.stack([np.full(N_FRAMES, 10), np.zeros(N_FRAMES), np.round(40 * ramp), np.zeros(N_FRAMES)], 1).astype(int)
    s.expression = np.stack([np.ones(N_FRAMES), np.round(50 * ramp)] + [np.zeros(N_FRAMES)] * 4, 1).astype(int)
    s.mask[:, :2] = True
    return s


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    d = tmp_path_factory.mktemp("viewer")
    stream = _talk_stream()
    fap.write(stream, d / "talk.fap")
    out = d / "page"
    r = CliRunner().invoke(app, ["view", str(MODEL), "-o", str(out), "--fap", str(d / "talk.fap")])
    assert r.exit_code == 0, r.output
    return out, fap.read(d / "talk.fap")


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = launch(p)
        yield b
        b.close()


@pytest.fixture(scope="module")
def glb_model(tmp_path_factory):
    from headmodel import adt as adt_mod

    path = tmp_path_factory.mktemp("glb") / "head.glb"
    path.write_bytes(build_glb(vrml97.read(MODEL / "generic_head.wrl"), adt_mod.read(ADT_PATH), base_dir=MODEL))
    return gltf_read.read(path)


def _canvas(page) -> np.ndarray:
    import imageio.v3 as iio

    page.evaluate("window.headforge.drawn()")
    return iio.imread(io.BytesIO(page.locator("#view canvas").screenshot()))[..., :3].astype(np.int16)


def _front_camera():
    scene = vrml97.read(MODEL / "generic_head.wrl")
    pts = np.concatenate([(m[:3, :3] @ s.geometry.points.T + m[:3, 3:]).T for s, m in scene.shapes()])
    return scene, camera_preset("front", pts.min(0), pts.max(0), (SIZE, SIZE))


def _mouth_box(cam, *, margin: int) -> tuple[int, int, int, int]:
    """(y0, y1, x0, x1) pixel box of the neutral head's lip and chin feature points (2.x, 8.x)."""
    scene = vrml97.read(MODEL / "generic_head.wrl")
    fps = feature_point_positions(scene, read_feature_points(MODEL / "feature_points.json"))
    uv, _ = cam.project(np.array([fps[k] for k in fps if k.split(".")[0] in ("2", "8")]))
    x0, y0 = np.floor(uv.min(0)).astype(int) - margin
    x1, y1 = np.ceil(uv.max(0)).astype(int) + margin
    return max(y0, 0), y1, max(x0, 0), x1


def _set_camera(page, cam) -> None:
    eye = cam.center * 1e-3
    page.evaluate("([e, t, u]) => window.headforge.setCamera(e, t, u)",
                  [eye.tolist(), (eye + cam.R[2]).tolist(), (-cam.R[1]).tolist()])


def test_page_loads_from_file_without_console_errors(viewer, browser):
    out, _ = viewer
    page, errors = open_page(browser, (out / "index.html").as_uri())
    assert errors == []
    groups = page.eval_on_selector_all("#faps summary", "els => els.map(e => e.textContent.split(' ')[0])")
    assert {"jaw", "lips", "eyes", "eyelids", "brows", "head"} <= set(groups)
    assert page.locator("#fap-open_jaw").count() == 1
    assert page.locator("#visemes button:not([disabled])").count() >= 1
    page.close()


def test_slider_moves_the_mouth_region_only(viewer, browser):
    out, _ = viewer
    page, errors = open_page(browser, (out / "index.html").as_uri())
    page.evaluate(f"window.headforge.setSize({SIZE}, {SIZE})")
    scene, cam = _front_camera()
    _set_camera(page, cam)
    before = _canvas(page)
    page.locator("#fap-open_jaw").fill("1000")          # a person dragging the jaw slider
    after = _canvas(page)
    assert "open_jaw=1000" in page.evaluate("window.headforge.pose()")
    y0, y1, x0, x1 = _mouth_box(cam, margin=12)
    changed = np.abs(after - before).max(axis=2) > 24
    in_mouth = changed[y0:y1, x0:x1].mean()
    eyes_up = changed[: max(y0 - 60, 1)].mean()          # forehead and eyes, well above the mouth
    assert in_mouth > 0.05, in_mouth
    assert eyes_up < 0.002, eyes_up
    assert errors == []
    page.close()


def _silhouette(image: np.ndarray) -> np.ndarray:
    return (image < 250).any(axis=2)      # both draw on white; no lit surface reaches 250 in all channels


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_hash_pose_matches_pose_and_show_silhouette(viewer, browser, tmp_path):
    """The whole head's silhouette (the issue's test) and the Face mesh's alone: the head's
    outline hardly moves with the jaw (a neutral page scores 0.991 against the open jaw), the
    Face's does (the mouth opens a hole in it), so the second says the pose was drawn."""
    import imageio.v3 as iio

    from headmodel.render import render_arrays

    out, _ = viewer
    runner = CliRunner()
    r = runner.invoke(app, ["pose", str(MODEL), "--values", "open_jaw=1000", "-o", str(tmp_path / "posed.wrl")])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["show", str(tmp_path / "posed.wrl"), "-o", str(tmp_path / "show.png"),
                            "--size", str(SIZE), "--backend", "numpy"])
    assert r.exit_code == 0, r.output
    shown = iio.imread(tmp_path / "show.png")[..., :3].astype(np.int16)
    cam = scene_camera(vrml97.read(tmp_path / "posed.wrl"), "front", (SIZE, SIZE))   # show's camera
    page, errors = open_page(browser, (out / "index.html").as_uri() + "#open_jaw=1000")
    page.evaluate(f"window.headforge.setSize({SIZE}, {SIZE})")
    _set_camera(page, cam)
    assert _iou(_silhouette(shown), _silhouette(_canvas(page))) >= IOU_MIN
    posed = vrml97.read(tmp_path / "posed.wrl")
    face = _silhouette(render_arrays(posed.world_points("Face"), posed.node("Face").triangles(), cam,
                                     backend="numpy"))
    page.evaluate("window.headforge.only(['Face'])")
    drawn_face = _silhouette(_canvas(page))
    neutral = vrml97.read(MODEL / "generic_head.wrl")
    neutral_face = _silhouette(render_arrays(neutral.world_points("Face"), neutral.node("Face").triangles(), cam,
                                             backend="numpy"))
    moved = face != neutral_face                  # the pixels the pose changes in the Face's outline
    agree = float((drawn_face[moved] == face[moved]).mean())
    assert moved.sum() > 200 and agree >= MOVED_AGREE, (int(moved.sum()), agree)
    assert errors == []
    page.close()


def test_hash_pose_weights_and_node_drives_are_the_glb_players(viewer, browser, glb_model):
    out, _ = viewer
    page, errors = open_page(browser, (out / "index.html").as_uri() +
                             "#open_jaw=1000,raise_l_cornerlip=300,viseme=aa:oh:20,expression=joy:40,"
                             "head_yaw=20000,head_pitch=-9000,yaw_l_eyeball=-15000,pitch_r_eyeball=8000,thrust_jaw=200")
    got = np.array(page.evaluate("window.headforge.weights('Face')"))
    low = np.zeros(68)
    for n, v in {3: 1000, 12: 300, 49: 20000, 48: -9000, 23: -15000, 26: 8000, 14: 200}.items():
        low[n - 1] = v
    fv = FAPValues(low=low, viseme=[10, 13, 20], expression=[1, 40, 0, 0])
    np.testing.assert_allclose(got, glb_model.weights("Face", fv), atol=1e-9)
    posed = glb_model.pose(fv)
    for node in ("HeadX", "HeadY", "Jaw", "LeftEyeY", "RightEyeX"):
        m = np.array(page.evaluate(f"window.headforge.nodeWorld('{node}')")).reshape(4, 4)
        m[:3, 3] *= 1e3                                  # metres -> mm
        np.testing.assert_allclose(m, posed.world_matrix(node), atol=1e-4, err_msg=node)
    assert errors == []
    page.close()


def test_fap_stream_played_ends_at_its_last_frame(viewer, browser, glb_model):
    out, stream = viewer
    page, errors = open_page(browser, (out / "index.html").as_uri() + "#fap=talk.fap")
    page.wait_for_function("!window.headforge.player().playing", timeout=60_000)
    state = page.evaluate("window.headforge.player()")
    assert state["nFrames"] == N_FRAMES and state["frame"] == N_FRAMES - 1
    last = frame_values(stream, N_FRAMES - 1)
    np.testing.assert_allclose(page.evaluate("window.headforge.weights('Face')"),
                               glb_model.weights("Face", last), atol=1e-9)
    played = _canvas(page)
    page.evaluate("window.headforge.seek(0)")
    assert np.abs(_canvas(page) - played).max() > 24     # the last frame is not the first
    page.evaluate(f"window.headforge.seek({N_FRAMES - 1})")
    assert np.abs(_canvas(page) - played).max() <= 2     # and it is the stream's last frame
    assert errors == []
    page.close()


def _mask(faps, n=68):
    return " ".join("1" if k in faps else "0" for k in range(1, n + 1))


DIALECTS = {
    # Xface: CRLF, 4/6-field viseme and expression, FAPs held between frames
    "xface.fap": "\r\n".join([r"2.1 C:\x\take 25 3", _mask({3, 19}), "0 512 -100", _mask({19}), "1 300",
                              _mask({1, 2, 3}), "2 10 12 32 0 1 40 0 0 0 0 700"]) + "\r\n",
    # Greta: 69 mask entries (the 69th value skipped), one int per viseme / expression, a spaced name
    "greta.fap": "\n".join(["2.1 AU Interp 1.fap 25 2", _mask({12, 13, 19}, 69) + " ", "0 100 -80 40",
                            _mask({1, 2, 3, 69}, 69), "1 11 4 500 77"]),
    # VREng: 2.0, tabs, a comment, a frame gap
    "vreng.fap": "\n".join(["2.0 jag 5 2  # header", _mask({3, 48}), "4\t300\t20000", _mask({3}), "6\t-200"]),
}


def test_dialects_play_as_the_python_reader_reads_them(viewer, browser, glb_model, tmp_path):
    out, _ = viewer
    page, errors = open_page(browser, (out / "index.html").as_uri())
    for name, text in DIALECTS.items():
        (tmp_path / name).write_bytes(text.encode())
        stream = fap.read(tmp_path / name)
        page.evaluate("([t, n]) => window.headforge.loadFap(t, n)", [text, name])
        assert page.evaluate("window.headforge.player().nFrames") == stream.n_frames, name
        for i in range(stream.n_frames):
            page.evaluate(f"window.headforge.seek({i})")
            np.testing.assert_allclose(page.evaluate("window.headforge.weights('Face')"),
                                       glb_model.weights("Face", frame_values(stream, i)), atol=1e-9,
                                       err_msg=f"{name} frame {i}")
    assert errors == []
    page.close()
