"""Bookmarks in the spoken text: expressions and the model's own behaviour, timed by speech.

A bookmark is a script statement (:mod:`pipeline.script`) in angle brackets, written
without its time, which the speech supplies: the time the synthesizer reaches the
bookmark's place (the start of the next word)::

    Hello <joy 0.8 for 2 s> world <blink> <nod> and <turn 0.2> goodbye <turn 0>.

    <joy 0.8 for 2 s>   expression, intensity 0..1, held 2 s from the next word
                        (the model's own onset before and offset after)
    <joy 0.8>           ... held to the end of the speech (<joy>: intensity 1)
    <blink>             one blink of the model's duration
    <nod> <nod 0.2>     one nod (peak radians, + is down)
    <turn 0.2>          turn the head to 0.2 rad (+ is left) and hold

Every bookmark is checked by the script grammar itself (its statement is parsed with the
time filled in), before anything is synthesized.  ``<`` and ``>`` are not text: a ``<`` with
no ``>`` is an error, and ``&`` is spoken as written.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from xml.sax.saxutils import escape

from headmodel.errors import InputError
from headmodel.faps import EXPRESSIONS
from pipeline.script import Script, parse_script

__all__ = ["Bookmark", "parse_bookmarks", "ssml_text", "bookmark_script", "plain_text"]

_BOOKMARK = re.compile(r"<([^<>]*)>")
_FOR = re.compile(r"^([a-z]+)\s+(\S+)(?:\s+for\s+(\S+?)\s*s?)?$")


@dataclass(frozen=True)
class Bookmark:
    """One bookmark: its 0-based character position in the text, its source (``<...>``)
    and the script statement it stands for, with ``{t}`` where its time goes."""

    position: int
    source: str
    statement: str

    @property
    def mark(self) -> str:
        return f"b{self.position}"


def _statement(body: str) -> str:
    """The script statement of a bookmark's body, ``{t}`` for the time, ``{end}`` for the
    time left to the end of the speech."""
    b = " ".join(body.strip().lower().split())
    if b == "blink":
        return "blink at {t} s"
    if b.startswith("nod"):
        return f"{b} at {{t}} s"
    if b.startswith("turn"):
        return f"{b} at {{t}} s"
    if b in EXPRESSIONS[1:]:
        b += " 1"
    m = _FOR.match(b)
    if m:
        name, level, length = m.groups()
        return f"{name} {level} from {{t}} s for {length if length is not None else '{end}'} s"
    return b


def parse_bookmarks(text: str, path=None) -> tuple[str, list[Bookmark]]:
    """(the text without its bookmarks, the bookmarks in order); InputError naming the
    bookmark and its character position when the script grammar refuses it."""
    marks, plain, last = [], [], 0
    for m in _BOOKMARK.finditer(text):
        plain.append(text[last:m.start()])
        last = m.end()
        bm = Bookmark(m.start(), m.group(0), _statement(m.group(1)))
        try:
            parse_script(bm.statement.format(t=0, end=1), path)
        except InputError as e:
            reason = str(e).split(": ", 1)[-1] if path is not None else str(e)
            reason = reason.rsplit(" in '", 1)[0]
            raise InputError(f"bookmark {bm.source} at character {bm.position + 1}: {reason}",
                             path=path) from None
        marks.append(bm)
    rest = text[last:]
    starts = {bm.position for bm in marks}
    stray = [i for i, ch in enumerate(text) if ch == "<" and i not in starts]
    if stray:
        raise InputError(f"'<' at character {stray[0] + 1} opens a bookmark that is never closed "
                         f"with '>'", path=path)
    plain.append(rest)
    return "".join(plain), marks


def ssml_text(text: str, marks: list[Bookmark]) -> str:
    """The text as SSML for espeak-ng, each bookmark an ``<mark name="bN"/>`` in its place."""
    out, last = [], 0
    for bm in marks:
        out.append(escape(text[last:bm.position]))
        out.append(f'<mark name="{bm.mark}"/>')
        last = bm.position + len(bm.source)
    out.append(escape(text[last:]))
    return "<speak>" + "".join(out) + "</speak>"


def plain_text(text: str) -> str:
    """The text with its bookmarks removed (what is spoken)."""
    return _BOOKMARK.sub(" ", text)


def bookmark_script(marks: list[Bookmark], times: dict, duration_s: float, fps: float, *,
                    extra: list[str] = (), path=None) -> Script:
    """The Script of the bookmarks at their spoken times (``times``: mark name -> seconds),
    lasting ``duration_s`` at ``fps``, plus ``extra`` statements (the model's own behaviour)."""
    lines = [f"duration {duration_s!r} s", f"fps {fps!r}"]
    for bm in marks:
        t = min(float(times.get(bm.mark, duration_s)), duration_s)
        lines.append(bm.statement.format(t=repr(t), end=repr(max(duration_s - t, 0.0))))
    lines += list(extra)
    return parse_script("\n".join(lines), path)
