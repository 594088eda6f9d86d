"""The second renderer's photo pairs (tests/helpers/foreign_subjects.py), rendered once per seed
into a folder and read back by the next study: a render is deterministic in its seed and
takes a minute, the fit a few seconds.  Delete the folder after changing the renderer."""

from __future__ import annotations

import pickle
import shutil
import tempfile
from pathlib import Path

__all__ = ["HEADS", "RENDERS", "rendered"]

HEADS = Path(tempfile.gettempdir()) / "headforge_foreign_heads"
"""Where helpers.foreign_subjects.ict_painted_head keeps the painted heads."""

RENDERS = Path(tempfile.gettempdir()) / "headforge_foreign_renders"
"""Where the photo pairs are kept."""


def rendered(seed: int, head, look, renders: Path | None = None) -> tuple[Path, dict]:
    """(subject folder, truth) of seed's photo pair of the painted head (ForeignHead) in look
    (ForeignLook), from renders (a folder; None: RENDERS), rendering it there first when it
    is not; the truth as helpers.foreign_subjects.write_foreign_subject gives it."""
    from helpers.foreign_subjects import write_foreign_subject

    renders = RENDERS if renders is None else Path(renders)
    subject, cache = renders / f"subj_{seed}", renders / f"truth_{seed}.pkl"
    if cache.exists() and (subject / "subject.toml").exists():
        return subject, pickle.loads(cache.read_bytes())
    renders.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=renders) as tmp:
        # written whole, then moved: an interrupted render leaves nothing half done
        part, truth = write_foreign_subject(Path(tmp) / subject.name, head, seed, look)
        if subject.exists():
            shutil.rmtree(subject)
        part.rename(subject)
    cache.write_bytes(pickle.dumps(truth))
    return subject, truth
