"""Writes docs/arkit_mapping.md from headmodel.arkit.ARKIT_FAPS (the table is the code's).

Usage: .venv/bin/python tools/arkit_mapping_doc.py > docs/arkit_mapping.md
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from headmodel.arkit import ARKIT_FAPS  # noqa: E402
from headmodel.faps import fap_by_number  # noqa: E402

INTRO = """# ARKit's 52 blend shapes as MPEG-4 FAPs

`headforge export MODEL --arkit -o head.glb` (or `.usda`) adds the 52 ARKit-named targets to the
model's Face, after the ADT's own; `headforge animate MODEL --arkit-csv take.csv -o take.mp4` and
`headforge export MODEL --arkit-csv take.csv -o take.glb` play a Live Link Face CSV recording
through the model's ADT (its weights mapped to FAPs by this table, its HeadYaw / HeadPitch /
HeadRoll columns, radians, to head_yaw / head_pitch / head_roll).

Each ARKit shape at weight 1 is the FAP amplitudes below (FAP units; a FAP's unit is its FAPU,
so the same numbers suit every face); weight w scales them and shapes add, as FAPs superpose.
A target is the ADT's mesh motion at that combination (`headmodel.arkit.arkit_targets`).
"Left" is the face's own left in both ARKit and MPEG-4 (`_l_`). The eyeLook shapes and jawOpen /
jawLeft / jawRight / jawForward also turn or move Transforms (eyes, jaw): as morph targets they
carry only the skin's motion (eyeLookIn/Out: none, a zero target kept so all 52 names exist);
the glTF record `extras.headforge.extraTargets[k].faps` names the FAPs so a player can drive the
nodes too (their `drives`), and `--arkit-csv` playback moves them through the ADT itself.

The amplitudes are this project's first choice, set to look like Apple's reference faces on the
generic head within the FAPs' usable ranges; they are not measured from captures.
Source of truth: `headmodel/arkit.py` (this page is written from it by
`tools/arkit_mapping_doc.py`; `tests/headmodel/formats/test_arkit.py` checks they agree).

| ARKit shape | FAPs at weight 1 (FAP units) |
| --- | --- |
"""


def main() -> None:
    rows = []
    for name, faps in ARKIT_FAPS.items():
        cells = ", ".join(f"{fap_by_number(f).name} ({f}) {a:+g}" for f, a in faps.items())
        rows.append(f"| {name} | {cells} |")
    sys.stdout.write(INTRO + "\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
