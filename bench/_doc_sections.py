"""Replace one ``## `` section, or one ``### `` subsection of it, of a markdown document,
keeping every other section."""

from __future__ import annotations

from pathlib import Path

__all__ = ["replace_section", "replace_subsection", "subsections"]


def replace_section(doc: Path, heading: str, body: str) -> None:
    """Write ``heading`` + ``body`` in place of the section of ``doc`` that starts with
    ``heading`` (or after the last one when there is none)."""
    text = doc.read_text()
    before, _, rest = text.partition(heading)
    nxt = rest.find("\n## ")
    after = rest[nxt:] if nxt >= 0 else ""
    doc.write_text(before.rstrip() + "\n\n" + heading + body + after)


def subsections(doc: Path, heading: str) -> str:
    """The ``### `` subsections of the section ``heading`` of ``doc`` (from the first one to the
    section's end, '' when none), so that a driver rewriting the section can keep them."""
    text = doc.read_text()
    if heading not in text:
        return ""
    rest = text.partition(heading)[2]
    nxt = rest.find("\n## ")
    rest = rest[:nxt] if nxt >= 0 else rest
    k = rest.find("\n### ")
    return rest[k:].rstrip() + "\n" if k >= 0 else ""


def replace_subsection(doc: Path, section: str, heading: str, body: str) -> None:
    """Write ``heading`` + ``body`` in place of the subsection ``heading`` of the section
    ``section`` of ``doc`` (up to the next ``### `` or ``## ``), or at the section's end when
    it has none."""
    text = doc.read_text()
    head, _, rest = text.partition(section)
    nxt = rest.find("\n## ")
    sec, after = (rest[:nxt], rest[nxt:]) if nxt >= 0 else (rest, "")
    if heading in sec:
        pre, _, old = sec.partition(heading)
        ends = [k for k in (old.find("\n### "), len(old)) if k >= 0]
        sec = pre.rstrip() + "\n\n" + heading + body.rstrip() + "\n" + old[min(ends):]
    else:
        sec = sec.rstrip() + "\n\n" + heading + body.rstrip() + "\n"
    doc.write_text(head + section + sec.rstrip() + "\n" + after)
