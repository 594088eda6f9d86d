"""The subject manifest ``subject.toml``: read, validate, write.

Schema (DESIGN.md, "Subject directory"): top-level ``name`` and ``units``; a ``[neutral]``
table with either ``scan`` or ``photos = {front, side}``, optional ``landmarks``, ``board``,
``cameras``, ``marks`` (true: the skin carries painted dots or moles that the capture
registration follows from the neutral scan to each capture, adt_synthesis.skin_marks) and,
for photos, ``symmetric`` (default true: the far half of the face, which only the front
photo sees, takes its depth from the near half's mirror image; false for a markedly
asymmetric face, which then keeps the generic head's depth there; fitting.photo.symmetry); any
number of ``[[capture]]`` tables with ``file`` and one of ``fap``, ``expression`` or
``viseme`` plus ``value``.  Everything is checked before any work starts:
an unknown key, a missing file or an impossible value is an :class:`InputError` that names
the manifest, the line of the key where it can be found, and what was expected.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from fitting.photo.cameras import BoardSpec as Board   # the manifest's `board` table
from headmodel.errors import InputError
from subject.paths import outside_reason
from headmodel.atomic import atomic_write_text
from headmodel.faps import EXPRESSIONS, VISEMES, expression_number, fap_by_number, fap_number, viseme_number

__all__ = ["Subject", "Capture", "Photos", "Board", "UNITS", "UNIT_MM", "read_manifest",
           "write_manifest", "manifest_text"]

UNIT_MM = {"mm": 1.0, "cm": 10.0, "dm": 100.0, "m": 1000.0, "in": 25.4}
UNITS = tuple(UNIT_MM)
SCAN_SUFFIXES = (".ply", ".obj", ".stl", ".off", ".wrl", ".vrml")
PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg")
EXPORT_SUFFIXES = (".obj", ".ply", ".off", ".wrl", ".vrml")
DICTIONARIES = ("DICT_4X4_50", "DICT_4X4_100", "DICT_4X4_250", "DICT_5X5_50", "DICT_5X5_100",
                "DICT_5X5_250", "DICT_6X6_50", "DICT_6X6_100", "DICT_6X6_250", "DICT_7X7_50",
                "DICT_7X7_100", "DICT_7X7_250")
# An expression or viseme intensity is a 6-bit number in MPEG-4.
MAX_INTENSITY = 63
# No FAP of the table needs more than twice its usable range; beyond that a value is a typo.
RANGE_SLACK = 2.0
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

_TOP_KEYS = {"name", "units", "neutral", "capture", "temporal"}
_NEUTRAL_KEYS = {"scan", "photos", "landmarks", "board", "cameras", "export", "marks", "symmetric"}
_BOARD_KEYS = {"squares_x", "squares_y", "square_mm", "marker_mm", "dictionary"}
_CAPTURE_KEYS = {"file", "fap", "expression", "viseme", "value"}


@dataclass(frozen=True)
class Photos:
    front: Path
    side: Path


@dataclass(frozen=True)
class Capture:
    """One expression capture.

    kind   : 'fap' | 'expression' | 'viseme'
    fap    : FAP number (3..68 for kind 'fap', 2 for expressions, 1 for visemes)
    name   : the FAP name ('open_jaw'), expression ('joy') or viseme ('aa')
    value  : amplitude in FAP units, or intensity 0..63 for expressions and visemes
    """

    file: Path
    kind: str
    fap: int
    name: str
    value: float


@dataclass(frozen=True)
class Subject:
    """A validated subject directory.  All paths are absolute (under ``root``)."""

    root: Path
    name: str
    units: str
    neutral_scan: Path | None = None
    neutral_photos: Photos | None = None
    board: Board | None = None
    cameras: Path | None = None
    landmarks: Path | None = None
    captures: tuple[Capture, ...] = field(default_factory=tuple)
    # a same-topology export of the neutral the capture exports were made from (when they
    # were not made from the fitted model itself): their motion is measured against it
    neutral_export: Path | None = None
    # TEMPORAL blocks (ADT grammar, headmodel/temporal.py): this person's own timing
    temporal: Path | None = None
    # the skin carries dark marks (painted dots, moles) the capture registration follows
    marks: bool = False
    # photos: the face's far half given the near half's mirrored depth (fitting.photo.symmetry)
    symmetric: bool = True

    @property
    def unit_mm(self) -> float:
        """Millimetres per declared unit."""
        return UNIT_MM[self.units]


# -- reading ----------------------------------------------------------------------------

class _Ctx:
    """Where we are in the manifest, so every error can point at a line."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.lines = text.splitlines()

    def line_of(self, key: str, section: str | None = None, index: int = 0) -> int | None:
        """1-based line of ``key =`` inside ``[section]`` (the index-th ``[[section]]``)."""
        start, seen = 0, -1
        if section is not None:
            head = re.compile(rf"^\s*\[\[?\s*{re.escape(section)}\s*\]\]?\s*(#.*)?$")
            for i, ln in enumerate(self.lines):
                if head.match(ln):
                    seen += 1
                    if seen == index:
                        start = i + 1
                        break
            else:
                return None
        pat = re.compile(rf"^\s*{re.escape(key)}\s*=|[{{,]\s*{re.escape(key)}\s*=")
        for i in range(start, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[i]):
                break
            if pat.search(self.lines[i]):
                return i + 1
        return None

    def fail(self, message: str, key: str | None = None, section: str | None = None,
             index: int = 0) -> InputError:
        line = self.line_of(key, section, index) if key else None
        return InputError(message, path=self.path, line=line)


def read_manifest(path: str | Path) -> Subject:
    """Read and validate ``subject.toml`` (or a subject directory holding one).

    Raises InputError naming the file, the line and the problem; no other exception escapes
    for any file content.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "subject.toml"
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError("no subject manifest here (expected subject.toml)", path=path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read the manifest ({e})", path=path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(e))
        msg = re.sub(r"\s*\(at line.*\)$", "", str(e)) or "invalid TOML"
        raise InputError(f"not valid TOML: {msg}", path=path,
                         line=int(m.group(1)) if m else None,
                         column=int(m.group(2)) if m else None) from None
    return _subject(data, _Ctx(path, text), path.parent.resolve())


def _subject(data: dict, ctx: _Ctx, root: Path) -> Subject:
    _no_unknown(data, _TOP_KEYS, ctx, None)
    name = data.get("name")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ctx.fail(f"name must be a word of letters, digits, '_', '-' or '.' (got {name!r})", "name")
    units = data.get("units", "auto")  # auto: from the head's size (fitting.scan.units)
    if units not in UNIT_MM and units != "auto":
        raise ctx.fail(f"units must be one of auto | {' | '.join(UNITS)} (got {units!r})", "units")
    neutral = data.get("neutral")
    if not isinstance(neutral, dict):
        raise ctx.fail("missing [neutral] table (with scan = ... or photos = {front, side})")
    scan, photos, board, cameras, landmarks, export = _neutral(neutral, ctx, root)
    marks = neutral.get("marks", False)
    if not isinstance(marks, bool):
        raise ctx.fail(f"marks must be true or false (got {marks!r})", "marks", "neutral")
    symmetric = neutral.get("symmetric", True)
    if not isinstance(symmetric, bool):
        raise ctx.fail(f"symmetric must be true or false (got {symmetric!r})", "symmetric", "neutral")
    if "symmetric" in neutral and scan is not None:
        raise ctx.fail("symmetric applies to photos only (a scan sees both halves of the face)", "symmetric",
                       "neutral")
    caps = data.get("capture", [])
    if not isinstance(caps, list) or not all(isinstance(c, dict) for c in caps):
        raise ctx.fail("capture must be an array of tables ([[capture]])", "capture")
    captures = tuple(_capture(c, k, ctx, root) for k, c in enumerate(caps))
    temporal = _file(data["temporal"], "temporal", (".adt", ".txt"), ctx, root, None) if "temporal" in data else None
    return Subject(root=root, name=name, units=units, neutral_scan=scan, neutral_photos=photos,
                   board=board, cameras=cameras, landmarks=landmarks, captures=captures,
                   neutral_export=export, temporal=temporal, marks=marks, symmetric=symmetric)


def _no_unknown(table: dict, known: set[str], ctx: _Ctx, section: str | None, index: int = 0) -> None:
    for key in table:
        if key not in known:
            where = f"[{section}]" if section else "the top level"
            raise ctx.fail(f"unknown key {key!r} in {where} (expected one of {', '.join(sorted(known))})",
                           key, section, index)


def _file(value, key: str, suffixes: tuple[str, ...], ctx: _Ctx, root: Path,
          section: str | None, index: int = 0) -> Path:
    if not isinstance(value, str) or not value.strip() or "\x00" in value:
        raise ctx.fail(f"{key} must be a file name relative to the subject directory", key, section, index)
    p = Path(value)
    if p.suffix.lower() not in suffixes:
        raise ctx.fail(f"{key} = {value!r}: expected a {' / '.join(suffixes)} file", key, section, index)
    full = p if p.is_absolute() else root / p
    try:
        ok = full.is_file()
    except OSError:
        ok = False
    if not ok:
        raise ctx.fail(f"{key} = {value!r}: no such file in {root}", key, section, index)
    outside = outside_reason(full, root)
    if outside:
        raise ctx.fail(f"{key} = {value!r}: {outside}", key, section, index)
    return full


def _neutral(t: dict, ctx: _Ctx, root: Path):
    _no_unknown(t, _NEUTRAL_KEYS, ctx, "neutral")
    if ("scan" in t) == ("photos" in t):
        raise ctx.fail("[neutral] needs exactly one of scan = ... or photos = {front, side}",
                       "photos" if "photos" in t else None, "neutral")
    scan = photos = None
    if "scan" in t:
        scan = _file(t["scan"], "scan", SCAN_SUFFIXES, ctx, root, "neutral")
    else:
        ph = t["photos"]
        if not isinstance(ph, dict) or set(ph) != {"front", "side"}:
            raise ctx.fail("photos must be { front = \"...\", side = \"...\" }", "photos", "neutral")
        photos = Photos(_file(ph["front"], "front", PHOTO_SUFFIXES, ctx, root, "neutral"),
                        _file(ph["side"], "side", PHOTO_SUFFIXES, ctx, root, "neutral"))
    board = _board(t["board"], ctx) if "board" in t else None
    cameras = _file(t["cameras"], "cameras", (".json",), ctx, root, "neutral") if "cameras" in t else None
    landmarks = _file(t["landmarks"], "landmarks", (".json",), ctx, root, "neutral") if "landmarks" in t else None
    export = _file(t["export"], "export", EXPORT_SUFFIXES, ctx, root, "neutral") if "export" in t else None
    return scan, photos, board, cameras, landmarks, export


def _board(b, ctx: _Ctx) -> Board:
    if not isinstance(b, dict):
        raise ctx.fail("board must be an inline table {squares_x, squares_y, square_mm, ...}", "board", "neutral")
    _no_unknown(b, _BOARD_KEYS, ctx, "neutral")
    d = Board()
    sx, sy = b.get("squares_x", d.squares_x), b.get("squares_y", d.squares_y)
    for key, v in (("squares_x", sx), ("squares_y", sy)):
        if not isinstance(v, int) or isinstance(v, bool) or not 2 <= v <= 64:
            raise ctx.fail(f"board {key} must be an integer 2..64 (got {v!r})", key, "neutral")
    sq, mk = b.get("square_mm", d.square_mm), b.get("marker_mm", d.marker_mm)
    for key, v in (("square_mm", sq), ("marker_mm", mk)):
        if not _number(v) or not 0.5 <= v <= 1000:
            raise ctx.fail(f"board {key} must be a length in mm, 0.5..1000 (got {v!r})", key, "neutral")
    if mk >= sq:
        raise ctx.fail(f"board marker_mm ({mk}) must be smaller than square_mm ({sq})", "marker_mm", "neutral")
    dic = b.get("dictionary", d.dictionary)
    if dic not in DICTIONARIES:
        raise ctx.fail(f"board dictionary must be one of {', '.join(DICTIONARIES)} (got {dic!r})",
                       "dictionary", "neutral")
    return Board(sx, sy, float(sq), float(mk), dic)


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _capture(c: dict, k: int, ctx: _Ctx, root: Path) -> Capture:
    _no_unknown(c, _CAPTURE_KEYS, ctx, "capture", k)
    kinds = [key for key in ("fap", "expression", "viseme") if key in c]
    if len(kinds) != 1:
        raise ctx.fail(f"capture {k + 1} needs exactly one of fap, expression or viseme (got {kinds or 'none'})",
                       kinds[1] if len(kinds) > 1 else "file", "capture", k)
    kind = kinds[0]
    if "file" not in c:
        raise ctx.fail(f"capture {k + 1} has no file", kind, "capture", k)
    file = _file(c["file"], "file", SCAN_SUFFIXES, ctx, root, "capture", k)
    value = c.get("value")
    if not _number(value):
        raise ctx.fail(f"capture {k + 1}: value must be a number (got {value!r})", "value" if "value" in c else kind,
                       "capture", k)
    raw = c[kind]
    if not isinstance(raw, (str, int)) or isinstance(raw, bool):
        raise ctx.fail(f"capture {k + 1}: {kind} must be a name or a number (got {raw!r})", kind, "capture", k)
    try:
        if kind == "fap":
            num = fap_number(raw)
        elif kind == "expression":
            num, name = 2, EXPRESSIONS[expression_number(raw)]
        else:
            num, name = 1, VISEMES[viseme_number(raw)]
    except ValueError as e:
        raise ctx.fail(f"capture {k + 1}: {e}", kind, "capture", k) from None
    if kind == "fap":
        if num <= 2:
            raise ctx.fail(f"capture {k + 1}: FAP {num} is the {'viseme' if num == 1 else 'expression'} "
                           f"parameter; write {'viseme' if num == 1 else 'expression'} = \"name\" instead",
                           kind, "capture", k)
        f = fap_by_number(num)
        name = f.name
        if f.range_min is not None and f.range_max is not None:
            lo, hi = RANGE_SLACK * f.range_min, RANGE_SLACK * f.range_max
            if not lo <= value <= hi:
                raise ctx.fail(f"capture {k + 1}: value {value} of {name} is outside twice its usable range "
                               f"[{f.range_min}, {f.range_max}] (FAP units)", "value", "capture", k)
    elif not 0 <= value <= MAX_INTENSITY:
        raise ctx.fail(f"capture {k + 1}: {kind} intensity must be 0..{MAX_INTENSITY} (got {value})",
                       "value", "capture", k)
    return Capture(file=file, kind=kind, fap=num, name=name, value=float(value))


# -- writing ----------------------------------------------------------------------------

def _q(s: str) -> str:
    """A TOML basic string."""
    out = s.replace("\\", "\\\\").replace('"', '\\"')
    out = "".join(ch if ch >= " " and ch != "\x7f" else f"\\u{ord(ch):04x}" for ch in out)
    return f'"{out}"'


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 2 ** 53 else repr(float(v))


def _rel(p: Path, base: Path) -> str:
    try:
        return Path(p).resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return Path(p).as_posix()


def manifest_text(subject: Subject, base: Path | None = None) -> str:
    """The TOML text of ``subject``, paths relative to ``base`` (default: subject.root)."""
    base = Path(base) if base is not None else subject.root
    out = [f"name = {_q(subject.name)}", f"units = {_q(subject.units)}"]
    if subject.temporal is not None:
        out.append(f"temporal = {_q(_rel(subject.temporal, base))}")
    out += ["", "[neutral]"]
    if subject.neutral_scan is not None:
        out.append(f"scan = {_q(_rel(subject.neutral_scan, base))}")
    if subject.neutral_photos is not None:
        ph = subject.neutral_photos
        out.append(f"photos = {{ front = {_q(_rel(ph.front, base))}, side = {_q(_rel(ph.side, base))} }}")
    if subject.landmarks is not None:
        out.append(f"landmarks = {_q(_rel(subject.landmarks, base))}")
    if subject.board is not None:
        b = subject.board
        out.append(f"board = {{ squares_x = {b.squares_x}, squares_y = {b.squares_y}, "
                   f"square_mm = {_num(b.square_mm)}, marker_mm = {_num(b.marker_mm)}, "
                   f"dictionary = {_q(b.dictionary)} }}")
    if subject.cameras is not None:
        out.append(f"cameras = {_q(_rel(subject.cameras, base))}")
    if subject.neutral_export is not None:
        out.append(f"export = {_q(_rel(subject.neutral_export, base))}")
    if subject.marks:
        out.append("marks = true")
    if not subject.symmetric:
        out.append("symmetric = false")
    for c in subject.captures:
        out += ["", "[[capture]]", f"file = {_q(_rel(c.file, base))}",
                f"{c.kind} = {_q(c.name)}", f"value = {_num(c.value)}"]
    return "\n".join(out) + "\n"


def write_manifest(subject: Subject, path: str | Path) -> None:
    """Write ``subject`` as TOML to ``path`` (atomically), paths relative to its folder."""

    path = Path(path)
    atomic_write_text(path, manifest_text(subject, path.parent))
