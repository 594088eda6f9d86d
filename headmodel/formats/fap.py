"""ASCII ``.fap`` files: MPEG-4 FAP streams as Xface, Greta and VREng write them.

Layout (mpeg4-fba.md §4): a header ``<version> <name> <fps> <nFrames>``, then per frame a
mask line (0/1 per FAP 1..68) and a value line (frame number, then one value per masked FAP
in FAP order; FAP 1 viseme takes 4 fields, FAP 2 expression 6).

Dialects the reader accepts:

- **Xface**: CRLF line ends, a Windows path as the name, 68 mask entries, 4/6-field
  viseme/expression.
- **Greta**: the name may hold spaces (the name is everything between the first token and
  the last two), 69 mask entries (the 69th is not a FAP: its value, if masked, is skipped),
  and viseme/expression as *one* int each.  Which form a 69-entry frame uses is decided by
  counting the values on its line: ``low + 4·viseme + 6·expression`` means Xface fields,
  ``low + viseme + expression`` means Greta's single ints (taken as select1 with full
  weight: blend 63, intensity 63).  A 68-entry mask always means the 4/6-field form.
- **VREng**: tab-separated values, version ``2.0``.  VREng divides 2.0 values by 20; we do
  **not**: its sample ``jag.fap`` (2.0) carries open_jaw up to 573 MNS/1024 and head_yaw up
  to 45619 AU (26°), which are ordinary FAP amplitudes, while /20 would make them 3 % of the
  jaw range and 1.3°.  VREng's divisors are conversions into its own model's units (its BAP
  divisor 1745 = π·1e5/180 turns AU into degrees), not part of the file format.
- ``#`` starting a token comments out the rest of the line; blank lines, tabs, trailing
  spaces and CR/LF/CRLF line ends are all fine.

A frame that does not transmit a FAP gets, by ``missing``: ``'hold'`` its last transmitted
value (VREng; the default, since a stream that sends only what changes then plays
correctly), ``'default'`` its neutral value, ``'zero'`` 0 (Xface), or ``'nan'`` NaN (raw, for
tools that need to know what was sent).  ``'default'`` and ``'zero'`` give the same numbers:
every FAP's neutral value is 0 and the BIFS Viseme/Expression fields default to 0/FALSE;
both names exist because players document it either way.  ``viseme_def`` and
``expression_def`` are never held: they mark *this* frame's low-level FAPs as defining the
viseme/expression, an event rather than a state.

Frame numbers must increase; gaps are filled as frames that transmit nothing.  A frame count
that differs from the header's is a :class:`FAPFileWarning` (the frames themselves are
consistent; truncated streams still play), any other deviation an :class:`InputError` naming
the line.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headmodel.atomic import atomic_write_text
from headmodel.errors import InputError
from headmodel.faps import N_FAPS
from headmodel.formats._fap_lines import (EXPRESSION_MAX, VISEME_MAX, EXPRESSION_FIELDS, MAX_FRAMES,
                                          VISEME_FIELDS, parse_header, Record, parse_records, token_lines)

__all__ = ["FAPStream", "FAPFileWarning", "read", "parse", "write", "format_stream",
           "MISSING_POLICIES", "VISEME_FIELDS", "EXPRESSION_FIELDS", "MAX_FRAMES"]

MISSING_POLICIES = ("hold", "default", "zero", "nan")

_NAME_UNSAFE = re.compile(r"[\s#]")


class FAPFileWarning(UserWarning):
    """A .fap file that reads fine but disagrees with itself (frame count vs header)."""


@dataclass(eq=False)
class FAPStream:
    """A FAP stream: N frames at ``fps``, starting at frame number ``first_frame``.

    values     : (N, 68) float64, column k is FAP k+1 in FAP units; columns 0 and 1 (FAPs 1, 2)
                 are always NaN (see viseme/expression).  NaN elsewhere: not transmitted.
    viseme     : (N, 4) int64 — select1, select2, blend, def (VISEME_FIELDS); zeros by default
    expression : (N, 6) int64 — select1, intensity1, select2, intensity2, init_face, def
    mask       : (N, 68) bool, True where the frame transmitted FAP k+1; default: the
                 non-NaN low-level values, and FAP 1 / FAP 2 in every frame if ``viseme`` /
                 ``expression`` is given
    """

    fps: float
    name: str
    version: str
    values: np.ndarray
    viseme: np.ndarray | None = None
    expression: np.ndarray | None = None
    mask: np.ndarray | None = None
    first_frame: int = 0

    def __post_init__(self) -> None:
        v = np.array(self.values, dtype=np.float64, ndmin=2)
        if v.ndim != 2 or v.shape[1] != N_FAPS:
            raise ValueError(f"values must be (N, {N_FAPS}), got shape {v.shape}")
        if np.isinf(v).any():
            raise ValueError("values must be finite or NaN")
        v[:, :2] = np.nan
        self.values = v
        n = len(v)
        sent_high = (self.viseme is not None, self.expression is not None)
        self.viseme = _int_block(self.viseme, n, VISEME_MAX, "viseme")
        self.expression = _int_block(self.expression, n, EXPRESSION_MAX, "expression")
        if self.mask is None:
            self.mask = ~np.isnan(v)
            self.mask[:, 0], self.mask[:, 1] = sent_high
        self.mask = np.asarray(self.mask, dtype=bool).reshape(n, N_FAPS)
        if not (self.fps > 0 and np.isfinite(self.fps)):
            raise ValueError(f"fps must be positive, got {self.fps}")
        self.fps = float(self.fps)
        self.first_frame = int(self.first_frame)

    @classmethod
    def empty(cls, n_frames: int, fps: float = 25.0, name: str = "HeadForge") -> "FAPStream":
        """A stream of ``n_frames`` frames that transmit nothing (values all NaN)."""
        return cls(fps, name, "2.1", np.full((n_frames, N_FAPS), np.nan))

    @property
    def n_frames(self) -> int:
        return len(self.values)

    @property
    def frame_numbers(self) -> np.ndarray:
        """(N,) int64 frame numbers as in the file."""
        return np.arange(self.first_frame, self.first_frame + self.n_frames, dtype=np.int64)

    def low_level(self, i: int) -> dict[int, float]:
        """Frame row ``i``'s non-NaN low-level FAPs as {FAP number: value}."""
        row = self.values[i]
        return {k + 1: float(row[k]) for k in np.flatnonzero(~np.isnan(row))}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FAPStream):
            return NotImplemented
        return (self.fps == other.fps and self.name == other.name and self.version == other.version
                and self.first_frame == other.first_frame
                and np.array_equal(self.values, other.values, equal_nan=True)
                and np.array_equal(self.viseme, other.viseme)
                and np.array_equal(self.expression, other.expression)
                and np.array_equal(self.mask, other.mask))


def _int_block(a, n: int, vmax: np.ndarray, what: str) -> np.ndarray:
    if a is None:
        return np.zeros((n, len(vmax)), dtype=np.int64)
    a = np.asarray(a)
    if a.shape != (n, len(vmax)):
        raise ValueError(f"{what} must be ({n}, {len(vmax)}), got shape {a.shape}")
    if not np.all(a == np.round(a)) or (a < 0).any() or (a > vmax).any():
        raise ValueError(f"{what} fields must be integers within the BIFS bounds 0..{vmax.tolist()}")
    return a.astype(np.int64)


# ------------------------------------------------------------------------------------------------
# reading

def read(path: str | Path, *, missing: str = "hold") -> FAPStream:
    """Read an ASCII .fap file (any dialect in the module docstring).

    missing : 'hold' | 'default' | 'zero' | 'nan' — what a frame that does not transmit a
              FAP gets (module docstring).
    Raises InputError(path=, line=) for a missing or malformed file.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError("FAP file not found", path=path) from None
    except OSError as e:
        raise InputError(f"cannot read FAP file ({e.strerror})", path=path) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")      # Windows tools write names in a code page
    return parse(text, path=path, missing=missing)


def parse(text: str, *, path=None, missing: str = "hold") -> FAPStream:
    """Parse .fap text; ``path`` only names the source in errors.  See :func:`read`."""
    if missing not in MISSING_POLICIES:
        raise InputError(f"missing must be one of {', '.join(MISSING_POLICIES)}, got {missing!r}")
    lines = token_lines(text)
    if not lines:
        raise InputError("empty FAP file: expected the header '<version> <name> <fps> <nFrames>'",
                         path=path, line=1)
    version, name, fps, n_header = parse_header(lines[0], path)
    records = parse_records(lines[1:], path)
    stream = _assemble(records, fps, name, version, missing)
    if len(records) != n_header:
        warnings.warn(FAPFileWarning(f"{path or '<text>'}:{lines[0][0]}: header says {n_header} frames, "
                                     f"the file holds {len(records)}"), stacklevel=2)
    return stream


def _assemble(records: list[Record], fps: float, name: str, version: str, missing: str) -> FAPStream:
    first = records[0].frame if records else 0
    n = records[-1].frame - first + 1 if records else 0
    rows = np.array([r.frame - first for r in records], dtype=np.int64)
    mask = np.zeros((n, N_FAPS), dtype=bool)
    values = np.full((n, N_FAPS), np.nan)
    viseme = np.zeros((n, 4), dtype=np.int64)
    expression = np.zeros((n, 6), dtype=np.int64)
    if records:
        mask[rows] = np.stack([r.mask for r in records])
        values[rows] = np.stack([r.low for r in records])
        viseme[rows] = np.stack([r.viseme for r in records])
        expression[rows] = np.stack([r.expression for r in records])
    _fill(values, mask, missing, nan=True)
    _fill(viseme[:, :3], np.repeat(mask[:, :1], 3, axis=1), missing)
    _fill(expression[:, :5], np.repeat(mask[:, 1:2], 5, axis=1), missing)
    return FAPStream(fps, name, version, values, viseme, expression, mask, first)


def _fill(a: np.ndarray, present: np.ndarray, missing: str, nan: bool = False) -> None:
    """Fill ``a`` (N, K) in place where ``present`` (N, K) is False, by the missing policy."""
    if missing == "nan" or a.size == 0:
        return
    if missing in ("default", "zero"):
        a[~present] = 0
        return
    n = len(a)
    src = np.where(present, np.arange(n)[:, None], -1)
    src = np.maximum.accumulate(src, axis=0)
    held = a[np.maximum(src, 0), np.arange(a.shape[1])]
    held[src < 0] = 0                # nothing sent yet: the neutral value
    a[...] = held
    if nan:
        a[:, :2] = np.nan


# ------------------------------------------------------------------------------------------------
# writing

def format_stream(stream: FAPStream) -> str:
    """The stream as interoperable .fap text (readable by Xface, Greta and VREng).

    Rules (mpeg4-fba.md §4.2): version 2.1 (a 2.0 header would make VREng divide by 20), a
    name without spaces or '#', exactly 68 mask entries, frames numbered 0..N-1, integer
    values (rounded), FAP 1/2 with 4/6 fields, LF line ends.  A frame masks every low-level
    FAP whose value is not NaN, and FAPs 1/2 where ``stream.mask`` says they are sent.
    """
    low = stream.values
    if stream.n_frames and (np.abs(np.nan_to_num(low)) >= 2**53).any():
        raise ValueError("FAP values must be below 2**53 to be written as integers")
    mask = np.zeros((stream.n_frames, N_FAPS), dtype=bool)
    mask[:, :2] = stream.mask[:, :2]
    mask[:, 2:] = ~np.isnan(low[:, 2:])
    ints = np.rint(np.nan_to_num(low)).astype(np.int64)
    name = _NAME_UNSAFE.sub("_", stream.name) or "HeadForge"
    out = [f"2.1 {name} {_number(stream.fps)} {stream.n_frames}"]
    for i in range(stream.n_frames):
        m = mask[i]
        fields = [str(i)]
        if m[0]:
            fields += [str(x) for x in stream.viseme[i]]
        if m[1]:
            fields += [str(x) for x in stream.expression[i]]
        fields += [str(x) for x in ints[i, 2:][m[2:]]]
        out.append(" ".join("1" if b else "0" for b in m))
        out.append(" ".join(fields))
    return "\n".join(out) + "\n"


def write(stream: FAPStream, path: str | Path) -> None:
    """Write ``stream`` to ``path`` atomically (see :func:`format_stream`)."""
    atomic_write_text(path, format_stream(stream))


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 2**53 else repr(float(x))
