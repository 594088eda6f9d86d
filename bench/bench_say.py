"""Visual TTS speed, against real time (the speech's own duration) as the baseline.

- stream: text -> espeak-ng speech + coarticulated FAP stream (``pipeline.speech.talk``),
  seconds of speech per second of compute (target >= 10x);
- mp4: the whole ``headforge say MODEL TEXT -o talk.mp4`` as a user runs it (start-up, model
  load, lip measurement, stream, rendering at 256 px, H.264 + AAC mux, .fap/.wav/timeline),
  speech seconds per wall second (target >= 1x on 2 cores).

Model: the demo model (out/demo/model, `make demo`) when it exists, else the generic head.
Run: .venv/bin/python bench/run.py say
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT = ("Hello <joy 0.8 for 2 s> world, my name is Bob. <blink> I build <nod> talking heads "
        "from scans and photos, and they speak with their own voice.")


def _model() -> tuple[Path, str]:
    demo = ROOT / "out" / "demo" / "model"
    if demo.is_dir():
        return demo, "demo model (out/demo/model)"
    return ROOT / "data" / "generic_head", "generic head (no out/demo/model)"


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
    for size in ("256", "192"):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            subprocess.run([*exe, "say", str(model), TEXT, "-o", os.path.join(d, "talk.mp4"), "--size", size],
                           check=True, capture_output=True)
            wall = time.perf_counter() - t0
        print(f"  {'mp4, headforge say, ' + size + ' px':<34}{wall:9.3f}{speech_s / wall:13.2f}")
    print(f"  (cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
