"""Playing a high-level script on a model: script -> this model's FAP stream -> video.

The stream is made with the model's own TEMPORAL parameters (:mod:`pipeline.script_stream`),
written next to the video as ``<video>.fap`` so any MPEG-4 player can replay it.
"""

from __future__ import annotations

from pathlib import Path

from headmodel.adt_eval import FAPValues
from headmodel.formats import fap
from headmodel.temporal import TemporalParameters
from pipeline.model_dir import load_model
from pipeline.player import Player, write_mp4
from pipeline.script import parse_script
from pipeline.script_stream import script_to_stream

__all__ = ["model_stream", "animate_script"]


def model_stream(adt, script_text: str, *, seed: int = 0, name: str = "HeadForge", path=None):
    """FAPStream of a script for the model whose ADT is ``adt``."""

    temporal = TemporalParameters.from_blocks(adt.temporal)
    return script_to_stream(parse_script(script_text, path), temporal, seed=seed, name=name)


def animate_script(model: Path, script_text: str, video: Path, *, size: int = 384,
                   backend: str = "auto", seed: int = 0, log=print) -> Path:
    """Render ``script_text`` on ``model`` to ``video`` (.mp4); also writes ``video``.fap."""

    scene, adt, base_dir, name = load_model(model)
    stream = model_stream(adt, script_text, seed=seed, name=name)
    player = Player(scene, adt, "front", (size, size), backend=backend, base_dir=base_dir)
    log(f"animating {stream.n_frames} frames at {stream.fps:g} fps")
    frames = (player.render(FAPValues(stream.values[i], stream.viseme[i], stream.expression[i]))
              for i in range(stream.n_frames))
    write_mp4(frames, Path(video), stream.fps)
    # after the video: a render cut short must not leave a new stream beside an old video
    fap.write(stream, Path(video).with_suffix(".fap"))
    return Path(video)
