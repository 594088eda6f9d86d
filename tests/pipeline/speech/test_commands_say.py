"""headforge say: the mp4 with its audio, the .fap/.wav/timeline beside it, FAP frames on
stdout, and bad input as one line with exit status 2 and no output."""

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from helpers.gltf_validation import gltf_validator, issues_text
from helpers.play_cases import tiny_model

from headmodel.errors import InputError
from headmodel.faps import fap_number
from headmodel.formats import fap
from headmodel.generic import generic_dir
from pipeline.cli import app
from pipeline.speech.espeak import espeak_available, read_wav

pytestmark = pytest.mark.skipif(not espeak_available(), reason="libespeak-ng1 is not installed "
                                "(make setup installs espeak-ng)")
FAST = ["--size", "64", "--backend", "numpy"]


@pytest.fixture
def model(tmp_path):
    return tiny_model(tmp_path / "model")


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)


def _stream_seconds(path: Path) -> dict[str, float]:
    """Duration of the video and of the audio stream of an mp4, decoded by ffmpeg."""
    import imageio_ffmpeg

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    fps = float(next(r for r in imageio_ffmpeg.read_frames(str(path)))["fps"])
    pcm = subprocess.run([exe, "-v", "error", "-i", str(path), "-vn", "-f", "s16le", "-ac", "1",
                          "-ar", "22050", "-"], capture_output=True, check=True).stdout
    return {"video": n_frames / fps, "audio": len(pcm) / 2 / 22050}


@pytest.mark.parametrize("voice, text", [("en", "Hello <joy 0.8 for 1 s> world <blink> <nod>."),
                                         ("de", "Guten Morgen, <surprise 0.6> Bambus.")])
def test_mp4_with_audio_and_the_files_beside_it(model, tmp_path, voice, text):
    out = tmp_path / "talk.mp4"
    r = run("say", model, text, "-o", out, "--voice", voice, *FAST)
    assert r.exit_code == 0, r.output
    for name in ("talk.mp4", "talk.fap", "talk.wav", "talk_timeline.png"):
        assert (tmp_path / name).is_file(), name
    sec = _stream_seconds(out)
    assert abs(sec["video"] - sec["audio"]) <= 0.020, sec
    stream = fap.read(tmp_path / "talk.fap")
    samples, rate = read_wav(tmp_path / "talk.wav")
    assert abs(stream.n_frames / stream.fps - len(samples) / rate) < 1e-3
    assert abs(sec["video"] - stream.n_frames / stream.fps) < 1e-6 + 0.5 / stream.fps
    assert (stream.viseme[:, 0] > 0).mean() > 0.5          # the mouth moves while it speaks
    assert (stream.expression[:, 1] > 0).any()


def test_fap_output_renders_nothing_and_reads_back(model, tmp_path):
    out = tmp_path / "talk.fap"
    r = run("say", model, "One <blink> two three.", "-o", out, "--rate", "220", "--fps", "30")
    assert r.exit_code == 0, r.output
    assert not (tmp_path / "talk.mp4").exists()
    stream = fap.read(out)
    assert stream.fps == 30
    assert (tmp_path / "talk.wav").is_file() and (tmp_path / "talk_timeline.png").is_file()


def test_glb_output_carries_the_talk_as_its_animation(tmp_path):
    """On the generic head (the tiny model has no Face glTF can morph the way a player does):
    one animation as long as the talk, valid for the Khronos validator, the .wav beside it."""
    validate = gltf_validator()
    out = tmp_path / "talk.glb"
    r = run("say", generic_dir(), "Hello <joy 0.8 for 1 s> Bob.", "-o", out)
    assert r.exit_code == 0, r.output
    stream = fap.read(tmp_path / "talk.fap")
    assert (tmp_path / "talk.wav").is_file() and not (tmp_path / "talk.mp4").exists()
    data = out.read_bytes()
    assert data[:4] == b"glTF"
    n = struct.unpack_from("<I", data, 12)[0]                  # the JSON chunk comes first
    doc = json.loads(data[20:20 + n])
    assert len(doc["animations"]) == 1
    times = doc["accessors"][doc["animations"][0]["samplers"][0]["input"]]
    assert times["max"][0] == pytest.approx((stream.n_frames - 1) / stream.fps, abs=1e-4)
    report = validate(out)
    assert report["issues"]["numErrors"] == 0, issues_text(report)


def test_text_file_and_stdout_stream(model, tmp_path):
    text = tmp_path / "t.txt"
    text.write_text("Maybe <nod 0.1> tomorrow.", encoding="utf-8")
    p = subprocess.run([sys.executable, "-c", "from pipeline.cli import main; main()", "say", str(model),
                        "--text-file", str(text), "-o", "-"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    stream = fap.parse(p.stdout)
    assert stream.n_frames > 10 and np.nanmax(stream.values[:, fap_number("head_pitch") - 1]) > 0
    assert not list(tmp_path.glob("*.fap"))


@pytest.mark.parametrize("args, what", [
    (["Hello <jooy 1> world", "-o", "{d}/a.mp4"], "bookmark <jooy 1> at character 7: unknown expression"),
    (["Hello < world", "-o", "{d}/a.mp4"], "never closed"),
    (["Hello", "-o", "{d}/a.mp4", "--voice", "xx-nope"], "unknown espeak-ng voice"),
    (["Hello", "-o", "{d}/a.mp4", "--rate", "5"], "--rate must be"),
    (["Hello", "-o", "{d}/a.avi"], "expected a file ending in .mp4 or .fap or .glb"),
    (["<joy 1> <blink>", "-o", "{d}/a.mp4"], "no text to speak"),
    (["-o", "{d}/a.mp4"], "give the text"),
])
def test_bad_input_one_line_exit_2_no_output(model, tmp_path, args, what):
    d = tmp_path / "out"
    argv = [a.format(d=d) for a in args]
    p = subprocess.run([sys.executable, "-c", "from pipeline.cli import main; main()", "say", str(model), *argv],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert what in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not d.exists() or not any(d.iterdir())


def test_missing_text_file(model, tmp_path):
    r = run("say", model, "--text-file", tmp_path / "none.txt", "-o", tmp_path / "a.fap")
    assert isinstance(r.exception, InputError) and "none.txt" in str(r.exception)
