"""Line-level parsing of ASCII ``.fap`` text: the header, mask lines and value lines.

The dialects and the rules are in :mod:`headmodel.formats.fap`'s docstring; this module turns
text into one :class:`Record` per transmitted frame and raises InputError(path=, line=) on
anything malformed.  Assembling records into a stream is :func:`headmodel.formats.fap.parse`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from headmodel.errors import InputError
from headmodel.faps import N_FAPS

__all__ = ["VISEME_FIELDS", "EXPRESSION_FIELDS", "MAX_FRAMES", "VISEME_MAX", "EXPRESSION_MAX", "Record",
           "token_lines", "parse_header", "parse_records"]

VISEME_FIELDS = ("viseme_select1", "viseme_select2", "viseme_blend", "viseme_def")
EXPRESSION_FIELDS = ("expression_select1", "expression_intensity1", "expression_select2",
                     "expression_intensity2", "init_face", "expression_def")
VISEME_MAX = np.array([31, 31, 63, 1])          # BIFS bounds (GPAC templates1.txt)
EXPRESSION_MAX = np.array([31, 63, 31, 63, 1, 1])
MAX_FRAMES = 200_000                             # 2.2 h at 25 fps; refuses absurd frame-number jumps
_INT = re.compile(r"[+-]?\d+\Z")
_NUM = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_COMMENT = re.compile(r"(?:^|(?<=\s))#.*")


def token_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line without comment) for every line that holds tokens."""
    out = []
    for no, raw in enumerate(re.split(r"\r\n|\r|\n", text), start=1):
        line = _COMMENT.sub("", raw)
        if line.strip():
            out.append((no, line))
    return out


def parse_header(entry: tuple[int, str], path) -> tuple[str, str, float, int]:
    no, line = entry
    spans = list(re.finditer(r"\S+", line))
    toks = [m.group() for m in spans]
    expected = "expected the header '<version> <name> <fps> <nFrames>'"
    if len(toks) < 3:
        raise InputError(f"{expected}, got {line.strip()!r}", path=path, line=no)
    version, fps_s, n_s = toks[0], toks[-2], toks[-1]
    if not _NUM.match(version) or version.split(".")[0].lstrip("+") != "2":
        kind = "a BAP (body animation) file, " if version in ("3.1", "3.2") else ""
        raise InputError(f"{kind}{expected} with version 2.0 or 2.1, got version {version!r}",
                         path=path, line=no)
    name = line[spans[0].end():spans[-2].start()].strip()
    if not _NUM.match(fps_s) or not (0 < float(fps_s) < float("inf")):
        raise InputError(f"{expected}: the frame rate must be a positive number, got {fps_s!r}",
                         path=path, line=no)
    if not _INT.match(n_s) or int(n_s) < 0:
        raise InputError(f"{expected}: the frame count must be an integer >= 0, got {n_s!r}",
                         path=path, line=no)
    return version, name, float(fps_s), int(n_s)


@dataclass
class Record:
    frame: int
    mask: np.ndarray          # (68,) bool
    low: np.ndarray           # (68,) float64, NaN where not transmitted
    viseme: np.ndarray        # (4,) int64
    expression: np.ndarray    # (6,) int64


def parse_records(lines: list[tuple[int, str]], path) -> list[Record]:
    out: list[Record] = []
    for k in range(0, len(lines), 2):
        mask_no, mask_line = lines[k]
        mask, greta_mask, extra = _mask(mask_no, mask_line, path)
        if k + 1 >= len(lines):
            raise InputError("the file ends after a mask line: expected the frame's value line "
                             "'<frame number> <values>'", path=path, line=mask_no)
        rec = _values(lines[k + 1], mask, greta_mask, extra, path)
        if out and rec.frame <= out[-1].frame:
            raise InputError(f"frame number {rec.frame} does not follow frame {out[-1].frame}: frame "
                             f"numbers must increase", path=path, line=lines[k + 1][0])
        if rec.frame - (out[0].frame if out else rec.frame) >= MAX_FRAMES:
            raise InputError(f"frame number {rec.frame} makes the stream longer than {MAX_FRAMES} frames",
                             path=path, line=lines[k + 1][0])
        out.append(rec)
    return out


def _mask(no: int, line: str, path) -> tuple[np.ndarray, bool, bool]:
    """(mask (68,) bool, Greta's 69-entry form?, its 69th entry set?)"""
    toks = line.split()
    if len(toks) not in (N_FAPS, N_FAPS + 1):
        raise InputError(f"expected a mask line of {N_FAPS} entries 0/1 ({N_FAPS + 1} in Greta files), "
                         f"got {len(toks)} entries", path=path, line=no)
    bad = [t for t in toks if t not in ("0", "1")]
    if bad:
        raise InputError(f"mask entries must be 0 or 1, got {bad[0]!r}", path=path, line=no)
    bits = np.array(toks) == "1"
    greta = len(toks) > N_FAPS
    return bits[:N_FAPS], greta, greta and bool(bits[N_FAPS])


def _values(entry: tuple[int, str], mask: np.ndarray, greta_mask: bool, extra: bool, path) -> Record:
    no, line = entry
    spans = list(re.finditer(r"\S+", line))
    toks = [m.group() for m in spans]
    if not _INT.match(toks[0]) or not 0 <= int(toks[0]) < 2**31:
        raise InputError(f"expected a frame number (integer 0..2**31-1) starting the value line, got {toks[0]!r}",
                         path=path, line=no, column=spans[0].start() + 1)
    for m in spans[1:]:
        if not _NUM.match(m.group()):
            raise InputError(f"expected a number, got {m.group()!r}", path=path, line=no,
                             column=m.start() + 1)
    vals = toks[1:]
    n_low = int(mask[2:].sum())
    n_xface = n_low + 4 * int(mask[0]) + 6 * int(mask[1]) + int(extra)
    n_greta = n_low + int(mask[0]) + int(mask[1]) + int(extra)
    if len(vals) == n_xface:
        single_ints = False
    elif greta_mask and len(vals) == n_greta:
        single_ints = True
    else:
        raise InputError(_count_message(len(vals), n_xface, n_greta if greta_mask else n_xface,
                                        int(mask.sum()) + int(extra)), path=path, line=no)
    return _split(int(toks[0]), mask, vals, single_ints, no, path)


def _count_message(got: int, n_xface: int, n_greta: int, n_masked: int) -> str:
    alt = f" (or {n_greta} with Greta's one-int viseme/expression)" if n_greta != n_xface else ""
    return (f"expected {n_xface}{alt} values after the frame number for the {n_masked} FAPs masked in "
            f"the line above (FAP 1 takes 4 fields, FAP 2 takes 6), got {got}")


def _split(frame: int, mask: np.ndarray, vals: list[str], greta: bool, no: int, path) -> Record:
    pos = 0
    viseme = np.zeros(4, dtype=np.int64)
    expression = np.zeros(6, dtype=np.int64)
    for present, block, vmax, what in ((mask[0], viseme, VISEME_MAX, VISEME_FIELDS),
                                       (mask[1], expression, EXPRESSION_MAX, EXPRESSION_FIELDS)):
        if not present:
            continue
        width = 1 if greta else len(block)
        fields = vals[pos:pos + width]
        pos += width
        for j, tok in enumerate(fields):
            if not _INT.match(tok) or not 0 <= int(tok) <= vmax[j]:
                raise InputError(f"{what[j]} must be an integer 0..{vmax[j]}, got {tok!r}",
                                 path=path, line=no)
            block[j] = int(tok)
        if greta:
            block[2 if len(block) == 4 else 1] = 63   # one selection at full weight
    low = np.full(N_FAPS, np.nan)
    idx = np.flatnonzero(mask[2:]) + 2
    low[idx] = np.array(vals[pos:pos + len(idx)], dtype=np.float64)
    if not np.isfinite(low[idx]).all():
        raise InputError("FAP values must be finite numbers", path=path, line=no)
    return Record(frame, mask.copy(), low, viseme, expression)
