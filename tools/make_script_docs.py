"""docs/script_two_subjects.png: one animation script on two synthetic people.

    .venv/bin/python tools/make_script_docs.py [--work /tmp/headforge-script-docs]

Makes two synthetic subjects (different identities and temporal personalities), builds
their models, plays the same script through each model's own timing and puts frames at
the same instants side by side.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCRIPT = """duration 3.2 s
joy 1.0 from 0.2 s for 1.4 s
blink at 1.9 s
visemes from 2.2 s: aa 0.5 ou 0.4
"""
TIMES = (0.3, 0.6, 1.0, 1.75, 2.0, 2.45)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", type=Path, default=Path("/tmp/headforge-script-docs"))
    a = ap.parse_args(argv)
    hf = str(ROOT / ".venv" / "bin" / "headforge")
    keys = "open_jaw,close_t_l_eyelid,close_t_r_eyelid,raise_l_cornerlip,raise_r_cornerlip,expression:joy,viseme:aa"
    subprocess.run([hf, "synth", "-n", "2", "--seed", "11", "-o", str(a.work / "subjects"), "--no-photos",
                    "--no-capture-scans", "--keys", keys, "--export-formats", "obj"], check=True)
    from headmodel.adt_eval import FAPValues
    from headmodel.render import add_title, contact_sheet, save_png
    from pipeline.build import build_subject
    from pipeline.demo import model_stream
    from pipeline.model_dir import load_model
    from pipeline.player import Player

    tiles, labels = [], []
    for subj in sorted((a.work / "subjects").iterdir()):
        model = a.work / "models" / subj.name
        build_subject(subj, model, backend="numpy", log=print)
        scene, adt, base, name = load_model(model)
        stream = model_stream(adt, SCRIPT, name=name)
        player = Player(scene, adt, "front", (256, 256), backend="numpy", base_dir=base)
        for t in TIMES:
            i = int(round(t * stream.fps))
            img = player.render(FAPValues(stream.values[i], stream.viseme[i], stream.expression[i]))
            tiles.append(img)
            labels.append(f"{name} t={t:.2f}s joy {stream.expression[i, 1]}/63")
    sheet = contact_sheet(tiles, labels, cols=len(TIMES))
    save_png(ROOT / "docs" / "script_two_subjects.png",
             add_title(sheet, "one script, two models: " + SCRIPT.replace("\n", "; ").strip("; ")))
    print("wrote docs/script_two_subjects.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
