"""``headforge say``: visual text-to-speech, the model speaking a text with bookmarks.

``-o talk.mp4`` writes the video with the speech muxed in, and beside it ``talk.fap`` (the
FAP stream), ``talk.wav`` (the speech, as long as the video) and ``talk_timeline.png``
(phonemes, visemes and the stream on one time axis); ``-o talk.fap`` writes the last three
only (no rendering); ``-o talk.glb`` the model with the talk as its glTF animation and
the same three beside it; ``-o -`` prints the FAP stream to stdout frame by frame (``--live``:
at the stream's own pace, for a live player).  Bookmark syntax: :mod:`pipeline.speech.bookmarks`;
the pipeline: :mod:`pipeline.speech.talk`; docs/speech.md.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import typer

from headmodel.errors import InputError
from pipeline.cli import app, log, warn
from pipeline.output_check import check_backend, check_output_file
from pipeline.speech.timeline import timeline_png, write_timeline

__all__ = ["say", "side_outputs", "say_to_files"]

VIEWS = ("front", "three_quarter", "side")


def side_outputs(out: Path) -> dict[str, Path]:
    """The files written beside ``out`` (.mp4 or .fap): fap, wav, timeline."""
    return {"fap": out.with_suffix(".fap"), "wav": out.with_suffix(".wav"),
            "timeline": out.with_name(f"{out.stem}_timeline.png")}


def _read_text(text: str | None, text_file: Path | None) -> tuple[str, Path | None]:
    if (text is None) == (text_file is None):
        raise InputError("give the text to speak either as an argument or with --text-file FILE")
    if text_file is None:
        return text, None
    try:
        return text_file.read_text(encoding="utf-8"), text_file
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read the text ({e})", path=text_file) from None


@app.command()
def say(
    model: Path = typer.Argument(..., help="model directory, <name>.wrl or <name>.adt"),
    text: str = typer.Argument(None, help='the text, with bookmarks: "Hello <joy 0.8 for 2 s> world <blink>"'),
    output: str = typer.Option(..., "-o", "--output", help="talk.mp4, talk.fap, talk.glb (the talk as its animation), or - for FAP frames on stdout"),
    text_file: Path = typer.Option(None, "--text-file", help="read the text from a UTF-8 file"),
    voice: str = typer.Option("en", "--voice", help="espeak-ng voice or language: en, en-us, de, fr, ..."),
    rate: int = typer.Option(175, "--rate", help="speaking rate, words per minute (80..450)"),
    fps: float = typer.Option(25.0, "--fps", help="frame rate of the stream and video"),
    size: str = typer.Option("256", "--size", help="video frame size: N or WxH pixels"),
    view: str = typer.Option("front", "--view", help="front | three_quarter | side"),
    backend: str = typer.Option("numpy", "--backend", help="numpy (on --jobs threads) | open3d | auto"),
    jobs: int = typer.Option(min(2, os.cpu_count() or 1), "--jobs", min=1, help="render threads (numpy)"),
    seed: int = typer.Option(0, "--seed", help="the model's own random behaviour (blink times)"),
    own_blinks: bool = typer.Option(True, "--own-blinks/--no-own-blinks", help="the model's own blinking"),
    own_nods: bool = typer.Option(True, "--own-nods/--no-own-nods", help="the model's own nods at phrase ends"),
    live: bool = typer.Option(False, "--live", help="with -o -: send each frame at its time"),
) -> None:
    """The model speaks TEXT: espeak-ng speech, coarticulated visemes, bookmarked expressions."""
    from pipeline.player import parse_size
    from pipeline.speech.espeak import VoiceOptions
    from pipeline.speech.talk import TalkOptions

    body, text_path = _read_text(text, text_file)
    to_stdout = output == "-"
    out = Path(output)
    if not to_stdout:
        check_output_file(out, (".mp4", ".fap", ".glb"))
        for p in side_outputs(out).values():
            check_output_file(p)
    elif live is False and sys.stdout.isatty():
        warn("writing the FAP stream to a terminal")
    if view not in VIEWS:
        raise InputError(f"--view must be one of {', '.join(VIEWS)}, got {view!r}")
    check_backend(backend)
    w, h = parse_size(size)
    options = TalkOptions(voice=VoiceOptions(voice, rate), fps=fps, seed=seed,
                          own_blinks=own_blinks, own_nods=own_nods)
    if to_stdout:
        _stream_out(_talk(model, body, options, text_path)[-1].stream, live)
        return
    say_to_files(model, body, out, options=options, size=(w, h), view=view, backend=backend,
                 jobs=jobs, text_path=text_path)


def say_to_files(model: Path, text: str, out: Path, *, options=None, size=(256, 256), view: str = "front",
                 backend: str = "numpy", jobs: int = 2, text_path=None) -> Path:
    """``text`` spoken by ``model`` into ``out`` (.mp4: rendered with the audio muxed; .fap:
    the stream only) plus the .fap, .wav and timeline beside it (:func:`side_outputs`)."""
    from pipeline.speech.talk import TalkOptions

    scene, adt, base_dir, name, tk = _talk(model, text, options or TalkOptions(), text_path)
    png = None
    if out.suffix.lower() == ".mp4":
        w, h = size
        # the timeline is drawn while the frames render: the frame threads spend most of
        # their time in compiled loops that release the GIL
        with ThreadPoolExecutor(max_workers=1) as ex:
            picture = ex.submit(timeline_png, tk)
            _render(scene, adt, base_dir, tk, out, (w + w % 2, h + h % 2), view, backend, jobs)
            png = picture.result()
    elif out.suffix.lower() == ".glb":
        _write_glb(scene, adt, base_dir, tk, out)
    _write_sides(tk, side_outputs(out), png)
    return out


def _write_glb(scene, adt, base_dir, tk, out: Path) -> None:
    """The model with the talk as its animation (glTF has no audio: the .wav is beside it)."""
    from headmodel.formats.gltf import GlbOptions, write_glb

    try:
        size = write_glb(out, scene, adt, base_dir=base_dir, stream=tk.stream,
                         options=GlbOptions(animation_name=tk.stream.name or "say"))
    except ValueError as e:
        raise InputError(f"cannot export: {e}", path=out) from None
    log(f"wrote {out} ({size / 1e6:.2f} MB, {tk.stream.n_frames} frames at {tk.stream.fps:g} fps)")


def _talk(model: Path, body: str, options, text_path):
    from headmodel.phoneme_visemes import unknown_symbols
    from headmodel.temporal import TemporalParameters
    from pipeline.model_dir import load_model
    from pipeline.speech.lips import lip_opening_expressions
    from pipeline.speech.talk import talk

    scene, adt, base_dir, name = load_model(model)
    try:
        temporal = TemporalParameters.from_blocks(adt.temporal)
    except ValueError as e:
        raise InputError(f"the model's TEMPORAL blocks: {e}", path=model) from None
    held = lip_opening_expressions(scene, adt, temporal.mouth_closure.visemes)
    tk = talk(body, temporal, options=options, name=name, held_back=held, path=text_path)
    odd = unknown_symbols(p.symbol for p in tk.speech.phonemes)
    if odd:
        warn(f"phonemes without a viseme in the table, shown as E: {' '.join(odd)}")
    log(f"{name}: {tk.speech.duration_s:.2f} s of speech, {len(tk.speech.phonemes)} phonemes, "
        f"{tk.stream.n_frames} frames at {tk.stream.fps:g} fps")
    return scene, adt, base_dir, name, tk


def _render(scene, adt, base_dir, tk, out: Path, size, view, backend, jobs) -> None:
    from pipeline.player import write_mp4
    from pipeline.speech.espeak import write_wav
    from pipeline.speech.frames import stream_frames

    stream = tk.stream
    with tempfile.TemporaryDirectory(prefix=".say.", dir=out.parent if out.parent.exists() else None) as d:
        wav = Path(d) / "speech.wav"
        write_wav(tk.speech, wav)
        frames = stream_frames(scene, adt, stream, view=view, size=size, backend=backend,
                               base_dir=base_dir, jobs=jobs)
        n = write_mp4(frames, out, stream.fps, audio=wav)
    log(f"wrote {out} ({n} frames, {n / stream.fps:.2f} s, audio muxed)")


def _write_sides(tk, sides: dict[str, Path], png: bytes | None = None) -> None:
    from headmodel.formats import fap
    from pipeline.speech.espeak import write_wav

    fap.write(tk.stream, sides["fap"])
    write_wav(tk.speech, sides["wav"])
    write_timeline(tk, sides["timeline"], png=png)
    log(f"wrote {sides['fap']}, {sides['wav']} and {sides['timeline']}")


def _stream_out(stream, live: bool) -> None:
    """The .fap text on stdout: the header, then each frame's two lines (flushed per frame,
    and with ``live`` sent at the frame's time)."""
    from headmodel.formats import fap

    lines = fap.format_stream(stream).splitlines()     # the header, then mask and values per frame
    out = sys.stdout
    out.write(lines[0] + "\n")
    out.flush()
    t0 = time.monotonic()
    for i in range(stream.n_frames):
        if live:
            time.sleep(max(0.0, t0 + i / stream.fps - time.monotonic()))
        out.write(lines[1 + 2 * i] + "\n" + lines[2 + 2 * i] + "\n")
        out.flush()
