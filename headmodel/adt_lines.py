"""Where in an ADT file a table's vertex line is, for messages found after parsing.

Checks against the model (:func:`headmodel.adt.validate`: a vertex index past the
IndexedFaceSet's points) run on the parsed tables, which keep no line numbers; this finds
the line again in the file text so the message can name it like a parse error does.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["vertex_line"]

_MIAP = re.compile(r"^\s*MIAP\s+(\d+)(?:\s+(\S+))?")
_IFS = re.compile(r"^\s*IndexedFaceSet:\s*(\S+)")
_OTHER = re.compile(r"^\s*(?:Transform:|TEMPORAL\b)")


def vertex_line(path, fap: int, name: str | None, node: str, vertex: int) -> int | None:
    """1-based line of ``vertex <vertex>`` in the ``IndexedFaceSet: <node>`` block of table
    ``MIAP <fap> <name>`` of the ADT file ``path``; None when the file cannot be read or the
    line is not there (a .fdt.wrl, say)."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except (OSError, TypeError, ValueError):
        return None
    want = re.compile(rf"^\s*vertex\s+0*{int(vertex)}(?:\s|$)")
    in_table = in_node = False
    for no, line in enumerate(text.split("\n"), start=1):
        m = _MIAP.match(line)
        if m:
            in_table = int(m.group(1)) == fap and (name is None or m.group(2) in (None, name))
            in_node = False
            continue
        m = _IFS.match(line)
        if m:
            in_node = in_table and m.group(1) == node
            continue
        if _OTHER.match(line):
            in_node = False
            continue
        if in_node and want.match(line):
            return no
    return None
