"""A small high-level animation script, turned into a FAP stream by a model's own timing.

One script animates many models, each in its own way: the script says *what* happens
("joy 0.8 from 1.0 s for 5 s"), the model's TEMPORAL parameters say *how* (onset, climax,
offset, blink rhythm, nod speed).  Grammar, one statement per line or ``;``-separated,
``#`` starts a comment, times in seconds (the ``s`` is optional)::

    duration 8 s                      # length of the stream (default: last event + 1 s)
    fps 25                            # frame rate (default 25, at most 120)
    joy 0.8 from 1.0 s for 5 s        # expression, intensity 0..1, start, hold length
    blink at 2.5 s                    # one blink of this model's duration
    blinks                            # this model's own blinking over the whole stream
    nod at 3 s                        # one nod (head_pitch, + is down) of 0.12 rad
    nod 0.2 at 3 s                    # ... with its peak amplitude in radians
    turn 0.2 at 4 s                   # head turn to 0.2 rad (head_yaw, + is left), held
    visemes from 0.5 s: PP 0.12 aa 0.2 ou 0.15   # viseme sequence, name and seconds each

Expression names are MPEG-4's (joy, sadness, anger, fear, disgust, surprise); viseme
names are those of :data:`headmodel.faps.VISEMES`.  A script lasts at most
:data:`MAX_SCRIPT_S` seconds; nod and turn amplitudes are at most :data:`MAX_HEAD_RAD` radians
either way.  Events starting after the declared duration are dropped
(:func:`script_warnings` names them).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path


from headmodel.errors import InputError
from headmodel.faps import EXPRESSIONS, VISEMES, viseme_number

__all__ = ["Script", "parse_script", "read_script", "script_warnings", "MAX_SCRIPT_S",
           "MAX_HEAD_RAD", "MAX_FPS"]

# An hour covers any talk or scene a script is written for; every second costs a frame row
# per 1/fps in the .fap and a rendered frame, so a typo like `duration 100000` would
# otherwise mean hundreds of MB and days of rendering before anyone notices
MAX_SCRIPT_S = 3600.0
# FAP streams run at video rates; a higher rate only multiplies the frames to render
MAX_FPS = 120.0
# The head turns rigidly about the top of the spine with no neck deformation, so past ~45
# degrees the neck visibly tears; larger values are almost always degrees or AU typed as
# radians (`turn 5` would swing the head round backwards)
MAX_HEAD_RAD = 0.8

_NUM = r"(-?\d+(?:\.\d*)?|\.\d+)"
_S = r"\s*s?"
_PATTERNS = {
    "duration": re.compile(rf"^duration\s+{_NUM}{_S}$"),
    "fps": re.compile(rf"^fps\s+{_NUM}$"),
    "expression": re.compile(rf"^([a-z]+)\s+{_NUM}\s+from\s+{_NUM}{_S}\s+for\s+{_NUM}{_S}$"),
    "blink": re.compile(rf"^blink\s+at\s+{_NUM}{_S}$"),
    "blinks": re.compile(r"^blinks$"),
    "nod": re.compile(rf"^nod(?:\s+{_NUM})?\s+at\s+{_NUM}{_S}$"),
    "turn": re.compile(rf"^turn\s+{_NUM}\s+at\s+{_NUM}{_S}$"),
    "visemes": re.compile(rf"^visemes\s+from\s+{_NUM}{_S}\s*:\s*(.+)$"),
}


@dataclass
class Script:
    """Parsed script: lists of events, times in seconds."""

    duration_s: float | None = None
    fps: float = 25.0
    expressions: list[tuple[str, float, float, float]] = field(default_factory=list)  # name, level, start, length
    blinks_at: list[float] = field(default_factory=list)
    auto_blinks: bool = False
    nods: list[tuple[float, float]] = field(default_factory=list)        # time, amplitude rad
    turns: list[tuple[float, float]] = field(default_factory=list)       # time, angle rad
    visemes: list[tuple[str, float, float]] = field(default_factory=list)  # name, start, length
    # (start, end, line, statement) of every timed event, for messages that name the line
    events: list[tuple[float, float, int, str]] = field(default_factory=list)
    duration_line: int | None = None

    def end_s(self) -> float:
        ends = [s + n for _, _, s, n in self.expressions] + self.blinks_at + [t for t, _ in self.nods]
        ends += [t for t, _ in self.turns] + [s + n for _, s, n in self.visemes]
        return self.duration_s if self.duration_s is not None else (max(ends, default=0.0) + 1.0)


def read_script(path: str | Path) -> Script:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read script ({e})", path=path) from None
    return parse_script(text, path)


def parse_script(text: str, path=None) -> Script:
    """Parse the script grammar above; InputError naming line and statement otherwise."""
    sc = Script()
    for lineno, raw in enumerate(text.splitlines(), start=1):
        for stmt in raw.split("#", 1)[0].split(";"):
            stmt = " ".join(stmt.strip().lower().split())
            if stmt:
                _statement(sc, stmt, path, lineno)
    if sc.duration_s is None and sc.events:
        start, end, lineno, stmt = max(sc.events, key=lambda e: e[1])
        if end + 1.0 > MAX_SCRIPT_S:
            raise InputError(f"the script would last {end + 1.0:g} s, more than the maximum "
                             f"{MAX_SCRIPT_S:g} s, in {stmt!r}", path=path, line=lineno)
    return sc


def script_warnings(sc: Script, path=None) -> list[str]:
    """One-line messages about a script that parses but may not do what was meant: events
    that start after the declared duration (dropped from the stream), or no events at all."""
    where = f"{path}: " if path is not None else ""
    if not sc.events and not sc.auto_blinks:
        return [f"{where}the script has no events; the stream is a still, neutral face"]
    if sc.duration_s is None:
        return []
    late = [(lineno, stmt) for start, _, lineno, stmt in sc.events if start > sc.duration_s]
    late = list(dict.fromkeys(late))        # a viseme sequence is one statement
    if not late:
        return []
    shown = ", ".join(f"line {n} {stmt!r}" for n, stmt in late[:4]) + (", ..." if len(late) > 4 else "")
    return [f"{where}{len(late)} statement(s) start after the duration {sc.duration_s:g} s "
            f"(line {sc.duration_line}) and are dropped: {shown}"]


def _statement(sc: Script, stmt: str, path, lineno: int) -> None:
    def err(msg):
        return InputError(f"{msg} in {stmt!r}", path=path, line=lineno)

    for kind, pat in _PATTERNS.items():
        m = pat.match(stmt)
        if not m:
            continue
        g = m.groups()
        if kind == "duration":
            sc.duration_s, sc.duration_line = _positive(g[0], err), lineno
            if sc.duration_s > MAX_SCRIPT_S:
                raise err(f"the duration is more than the maximum {MAX_SCRIPT_S:g} s")
        elif kind == "fps":
            sc.fps = _positive(g[0], err)
            if sc.fps > MAX_FPS:
                raise err(f"fps must be at most {MAX_FPS:g}")
        elif kind == "expression":
            if g[0] not in EXPRESSIONS[1:]:
                raise err(f"unknown expression {g[0]!r} (expected one of {', '.join(EXPRESSIONS[1:])})")
            level = float(g[1])
            if not 0.0 <= level <= 1.0:
                raise err("expression intensity must be in 0..1")
            start, length = _nonneg(g[2], err), _nonneg(g[3], err)
            sc.expressions.append((g[0], level, start, length))
            sc.events.append((start, start + length, lineno, stmt))
        elif kind == "blink":
            sc.blinks_at.append(_nonneg(g[0], err))
            sc.events.append((sc.blinks_at[-1], sc.blinks_at[-1], lineno, stmt))
        elif kind == "blinks":
            sc.auto_blinks = True
        elif kind == "nod":
            sc.nods.append((_nonneg(g[1], err), _head_angle(g[0], err) if g[0] else 0.12))
            sc.events.append((sc.nods[-1][0], sc.nods[-1][0], lineno, stmt))
        elif kind == "turn":
            sc.turns.append((_nonneg(g[1], err), _head_angle(g[0], err)))
            sc.events.append((sc.turns[-1][0], sc.turns[-1][0], lineno, stmt))
        elif kind == "visemes":
            t = _nonneg(g[0], err)
            toks = g[1].replace(",", " ").split()
            if len(toks) % 2:
                raise err("a viseme sequence is pairs of name and seconds")
            for name, dur in zip(toks[::2], toks[1::2]):
                try:
                    v = VISEMES[viseme_number(name)]
                except ValueError as e:
                    raise err(str(e)) from None
                d = _positive(dur, err)
                sc.visemes.append((v, t, d))
                sc.events.append((t, t + d, lineno, stmt))
                t += d
        return
    raise err("unknown statement (expected duration, fps, <expression> L from T for D, blink at T, "
              "blinks, nod at T, turn A at T or visemes from T: ...)")


def _number(s: str, err) -> float:
    """A finite number; a viseme's seconds are free tokens ('0-1.15', 'nan' are not numbers)."""
    try:
        v = float(s)
    except ValueError:
        raise err(f"expected a number, got {s!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise err(f"expected a finite number, got {s!r}")
    return v


def _positive(s: str, err) -> float:
    v = _number(s, err)
    if not v > 0:
        raise err("value must be > 0")
    return v


def _head_angle(s: str, err) -> float:
    v = _number(s, err)
    if abs(v) > MAX_HEAD_RAD:
        raise err(f"a head angle is in radians, at most {MAX_HEAD_RAD:g} either way")
    return v


def _nonneg(s: str, err) -> float:
    v = _number(s, err)
    if v < 0:
        raise err("time must be >= 0")
    return v
