"""Replace one ``## `` section of a markdown document, keeping every other section."""

from __future__ import annotations

from pathlib import Path

__all__ = ["replace_section"]


def replace_section(doc: Path, heading: str, body: str) -> None:
    """Write ``heading`` + ``body`` in place of the section of ``doc`` that starts with
    ``heading`` (or after the last one when there is none)."""
    text = doc.read_text()
    before, _, rest = text.partition(heading)
    nxt = rest.find("\n## ")
    after = rest[nxt:] if nxt >= 0 else ""
    doc.write_text(before.rstrip() + "\n\n" + heading + body + after)
