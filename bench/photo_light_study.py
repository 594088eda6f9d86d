"""The photo fit under hard light: a key light from the side or from above, casting the
nose's and the brow's shadows across the grid (synth.photos' default draws a soft key light
25 deg left to 85 deg right, 15-50 deg up).  Writes the "Light" section of
docs/photo_study.md.

    PYTHONPATH=. .venv/bin/python bench/photo_light_study.py [--seeds 1-6]
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from _doc_sections import replace_section  # noqa: E402
from _seeds import seed_list  # noqa: E402
from photo_framing_study import framing_study, table  # noqa: E402

# the light's direction in the head's frame (x: the face's left, y: up, z: out of the face)
VARIANTS = [
    ("key light from the side (az 85, el 15)", {}, {"light_dir": (0.996, 0.26, 0.087)}),
    ("key light from the other side (az -85, el 15)", {}, {"light_dir": (-0.996, 0.26, 0.087)}),
    ("key light from above (el 70)", {}, {"light_dir": (0.0, 0.94, 0.34)}),
]
SECTION = "## Light"


def main(argv) -> int:
    seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else [1, 2, 3, 4, 5, 6]
    rows = framing_study(seeds, VARIANTS)
    replace_section(ROOT / "docs" / "photo_study.md", SECTION,
                    f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_light_study.py --seeds "
                    f"{seeds[0]}-{seeds[-1]}`: each seed photographed under one hard key light, PNG, fitted as the "
                    "product fits (refusals with their reason).\n\n" + table(rows, VARIANTS))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
