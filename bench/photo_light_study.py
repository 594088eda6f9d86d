"""The photo fit under hard light: a key light from the side or from above, first shading by
the normal alone (synth.photos' default), then casting the nose's, the brow's and the jaw's
shadows across the grid (``PhotoSettings.shadows``, synth.shadows), hard and soft (the
default draws a key light 25 deg left to 85 deg right, 15-50 deg up, casting none).  Writes
the "Light" section of docs/photo_study.md.

    PYTHONPATH=. .venv/bin/python bench/photo_light_study.py [--seeds 1-6] [> log]
    PYTHONPATH=. .venv/bin/python bench/photo_light_study.py --from-log log

``--from-log`` writes the section from the rows a run printed (a JSON object a line), e.g.
of a run stopped after some seeds.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from _doc_sections import replace_section  # noqa: E402
from _seeds import seed_list  # noqa: E402
from photo_framing_study import framing_study, logged_rows, table  # noqa: E402

# the light's direction in the head's frame (x: the face's left, y: up, z: out of the face)
SIDE, OTHER, ABOVE = (0.996, 0.26, 0.087), (-0.996, 0.26, 0.087), (0.0, 0.94, 0.34)
# 60 deg to the side, 20 up: the nose's shadow falls across the far cheek while the cheek
# still faces the light (at 85 deg the far cheek turns away from it and is dark anyway)
SLANT = (0.814, 0.342, 0.470)
DARK_ROOM = {"ambient": 0.06, "fill": 0.02, "key": 1.0}
HARD, SOFT = {"shadows": True}, {"shadows": True, "light_radius_deg": 5.0}   # 5 deg: a 30 cm softbox at 1.7 m
VARIANTS = [
    ("key light from the side (az 85, el 15)", {}, {"light_dir": SIDE}),
    ("key light from the other side (az -85, el 15)", {}, {"light_dir": OTHER}),
    ("key light from above (el 70)", {}, {"light_dir": ABOVE}),
    ("side (az 85, el 15), hard cast shadows", HARD, {"light_dir": SIDE}),
    ("other side (az -85, el 15), hard cast shadows", HARD, {"light_dir": OTHER}),
    ("above (el 70), hard cast shadows", HARD, {"light_dir": ABOVE}),
    ("az 60, el 20, soft cast shadows (light radius 5 deg)", SOFT, {"light_dir": SLANT}),
    # the shadows above are lit by the shader's ambient 0.18-0.32 and fill 0.05-0.2; a room
    # with dark walls and no flash leaves them near black
    ("az 60, el 20, hard cast shadows, dark room (ambient 0.06, fill 0.02)", HARD,
     {"light_dir": SLANT, "light_kw": DARK_ROOM}),
    ("above (el 70), hard cast shadows, dark room", HARD, {"light_dir": ABOVE, "light_kw": DARK_ROOM}),
]
SECTION = "## Light"


def main(argv) -> int:
    if "--from-log" in argv:
        rows = logged_rows(Path(argv[argv.index("--from-log") + 1]))
        seeds = sorted({r["seed"] for r in rows})
    else:
        seeds = seed_list(argv[argv.index("--seeds") + 1]) if "--seeds" in argv else [1, 2, 3, 4, 5, 6]
        rows = framing_study(seeds, VARIANTS)
    replace_section(ROOT / "docs" / "photo_study.md", SECTION,
                    f"\n\nMade by `PYTHONPATH=. .venv/bin/python bench/photo_light_study.py --seeds "
                    f"{seeds[0]}-{seeds[-1]}`: each seed photographed under one key light from a fixed direction, PNG, "
                    "fitted as the product fits (refusals with their reason); 'cast shadows': "
                    "`PhotoSettings.shadows` (synth.shadows), the key light's shadows of the nose, the brow, the "
                    "jaw, the ears and the hair; soft: the light a disc of 5 deg radius (8 rays a pixel); dark "
                    "room: the shader's ambient and camera fill (drawn 0.18-0.32 and 0.05-0.2 per person) set to "
                    "0.06 and 0.02, the key to 1.\n\n" + table(rows, VARIANTS))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
