"""The synthetic subject of tests/adt_synthesis/test_registration_accuracy.py, written to a folder.

    PYTHONPATH=. .venv/bin/python bench/accuracy_subject.py OUT_DIR [--seed 5]

Seed 5, one scan capture per motion (an inner brow raise, an upper lid closing, an eyeball
turn, the wide jaw opening, a lip-corner stretch), so bench/measure_adt_accuracy.py can
measure the registration on the project's own subjects as that test does.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

KEYS = ("raise_l_i_eyebrow", "close_t_l_eyelid", "yaw_l_eyeball", "open_jaw", "stretch_l_cornerlip")


def main(argv=None) -> int:
    from synth.subject import SynthSettings, make_subject

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--seed", type=int, default=5)
    a = ap.parse_args(argv)
    s = SynthSettings(photos=None, keys=KEYS, negative_keys=(), amplitudes=(1.0,), dense=4, capture_files="scan")
    a.out.mkdir(parents=True, exist_ok=True)
    path, _ = make_subject(a.out, "acc", a.seed, s)
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
