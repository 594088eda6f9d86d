"""Visual TTS speed, against real time (the speech's own duration) as the baseline.

- stream: text -> espeak-ng speech + coarticulated FAP stream (``pipeline.speech.talk``),
  seconds of speech per second of compute (target >= 10x);
- mp4: the whole ``headforge say MODEL TEXT -o talk.mp4`` as a user runs it (start-up, model
  load, lip measurement, stream, rendering, H.264 + AAC mux, .fap/.wav/timeline), speech
  seconds per wall second (target >= 1x on 2 cores), and per CPU second of the process (on
  a shared machine the wall clock measures the other users too; speech seconds per CPU
  second, times the cores it keeps busy, is what an idle 2-core machine would give);
- baseline beside it: ``headforge animate MODEL --fap talk.fap`` of the same stream (the
  renderer the project had: one thread, backend auto), as the ratio say / animate in wall time.

Model: the demo model (out/demo/model, `make demo`) when it exists, else the generic head.
Run: .venv/bin/python bench/run.py say
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from headmodel.resources import generic_head_dir

ROOT = Path(__file__).resolve().parents[1]
TEXT = ("Hello <joy 0.8 for 2 s> world, my name is Bob. <blink> I build <nod> talking heads "
        "from scans and photos, and they speak with their own voice.")


def _model() -> tuple[Path, str]:
    demo = ROOT / "out" / "demo" / "model"
    if demo.is_dir():
        return demo, "demo model (out/demo/model)"
    return generic_head_dir(), "generic head (no out/demo/model)"


def main() -> None:
    from headmodel.temporal import TemporalParameters
    from pipeline.model_dir import load_model
    from pipeline.speech.talk import talk

    model, label = _model()
    _, adt, _, _ = load_model(model)
    temporal = TemporalParameters.from_blocks(adt.temporal)
    talk(TEXT, temporal)                                        # warm-up: library, voice
    times, speech_s = [], 0.0
    for _ in range(5):
        t0 = time.perf_counter()
        tk = talk(TEXT, temporal)
        times.append(time.perf_counter() - t0)
        speech_s = tk.speech.duration_s
    t = statistics.median(times)
    print(f"  model: {label}; speech {speech_s:.2f} s, {tk.stream.n_frames} frames at {tk.stream.fps:g} fps")
    print(f"  {'step':<34}{'seconds':>9}{'x real time':>13}")
    print(f"  {'baseline: real time':<34}{speech_s:9.3f}{1.0:13.2f}")
    print(f"  {'stream (speech + FAP stream)':<34}{t:9.3f}{speech_s / t:13.1f}")
    exe = [sys.executable, "-c", "from pipeline.cli import main; main()"]
    print(f"  {'command':<34}{'wall s':>9}{'x real time':>13}{'cpu s':>9}{'x per cpu s':>13}")
    for size in ("256", "192"):
        with tempfile.TemporaryDirectory() as d:
            say_wall, say_cpu = _timed([*exe, "say", str(model), TEXT, "-o", os.path.join(d, "talk.mp4"),
                                        "--size", size])
            ani_wall, ani_cpu = _timed([*exe, "animate", str(model), "--fap", os.path.join(d, "talk.fap"),
                                        "-o", os.path.join(d, "animate.mp4"), "--size", size])
        for label, wall, cpu in ((f"say, {size} px", say_wall, say_cpu),
                                 (f"baseline: animate, {size} px", ani_wall, ani_cpu)):
            print(f"  {label:<34}{wall:9.2f}{speech_s / wall:13.2f}{cpu:9.2f}{speech_s / cpu:13.2f}")
        print(f"  {'ratio animate / say (wall)':<34}{ani_wall / say_wall:9.2f}")
    print(f"  (cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f})")


def _timed(cmd) -> tuple[float, float]:
    """(wall seconds, CPU seconds user + system) of a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


if __name__ == "__main__":
    main()
