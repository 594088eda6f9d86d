"""The OBJ line classifier and the bulk numeric conversion behind :mod:`headmodel.formats.obj`.

One pass over the lines sorts them by keyword (keeping line numbers for messages); then
all ``v`` numbers, all ``vt`` numbers and all face corners are each converted by one numpy
call.  Face corners in a uniform style (``a``, ``a/t``, ``a//n``, ``a/t/n``) are checked by one
regular expression and split by replacing slashes; only mixed styles fall back to a
per-corner loop.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

from headmodel.errors import InputError

__all__ = ["ObjArrays", "parse_obj", "numbers_per_line"]

_I = r"[+-]?[0-9]+"
_STYLES = {  # style -> (whole-text check, components per corner, slash replacement)
    "v": (re.compile(rf"(?:[ \t]+{_I})*+[ \t]*"), 1, None),
    "v/t": (re.compile(rf"(?:[ \t]+{_I}/{_I})*+[ \t]*"), 2, "/"),
    "v//n": (re.compile(rf"(?:[ \t]+{_I}//{_I})*+[ \t]*"), 2, "//"),
    "v/t/n": (re.compile(rf"(?:[ \t]+{_I}/{_I}/{_I})*+[ \t]*"), 3, "/"),
}
_FLOAT_CHARS = re.compile(r"[^0-9eE+\-. \t]")


class ObjArrays(NamedTuple):
    points: np.ndarray
    colors: np.ndarray | None
    tex_points: np.ndarray | None
    face_sizes: np.ndarray
    face_index: np.ndarray
    tex_index: np.ndarray | None
    face_group: np.ndarray
    groups: list
    face_material: np.ndarray
    materials: list
    mtllib: list


class _Lines:
    def __init__(self):
        self.v, self.v_no, self.vt, self.vt_no = [], [], [], []
        self.f, self.f_no, self.f_nv, self.f_nvt, self.f_group, self.f_mat = [], [], [], [], [], []
        self.groups: dict = {None: 0}
        self.materials: dict = {}
        self.mtllib: list[str] = []


def _classify(text: str) -> _Lines:
    L = _Lines()
    group, mat = 0, -1
    for no, line in enumerate(text.splitlines(), 1):
        if not line:
            continue
        if line[0] in " \t":
            line = line.lstrip()
        tag, _, rest = line.partition(" ")
        if "\t" in tag:
            tag, _, rest = line.partition("\t")
        if "#" in rest:
            rest = rest.split("#", 1)[0]
        if tag == "v":
            L.v.append(rest), L.v_no.append(no)
        elif tag == "vt":
            L.vt.append(rest), L.vt_no.append(no)
        elif tag == "f":
            L.f.append(rest), L.f_no.append(no), L.f_nv.append(len(L.v)), L.f_nvt.append(len(L.vt))
            L.f_group.append(group), L.f_mat.append(mat)
        elif tag in ("g", "o"):
            group = L.groups.setdefault(rest.strip() or None, len(L.groups))
        elif tag == "usemtl":
            mat = L.materials.setdefault(rest.strip(), len(L.materials))
        elif tag == "mtllib" and rest.strip():
            L.mtllib.extend(rest.split())
    return L


def numbers_per_line(payloads: list[str], line_no: list[int], what: str, path) -> tuple[np.ndarray, np.ndarray]:
    """All numbers of the lines -> (values (sum,), count per line (n,))."""
    counts = np.array([len(s.split()) for s in payloads], dtype=np.int64)
    joined = " ".join(payloads)
    vals = None
    if _FLOAT_CHARS.search(joined) is None:
        try:
            vals = np.array(joined.split(), dtype=np.float64)
        except ValueError:
            vals = None
    if vals is None or not np.isfinite(vals).all():  # slow path: find the bad number's line
        out = []
        for s, no in zip(payloads, line_no):
            for tok in s.split():
                try:
                    x = float(tok) if _FLOAT_CHARS.search(tok) is None else np.nan
                except ValueError:
                    x = np.nan
                if not np.isfinite(x):
                    raise InputError(f"expected a number on a {what} line, found {tok!r}", path=path, line=no)
                out.append(x)
        vals = np.array(out, dtype=np.float64)
    return vals, counts


def _vertices(L: _Lines, path):
    if not L.v:
        return np.zeros((0, 3)), None
    vals, counts = numbers_per_line(L.v, L.v_no, "v", path)
    bad = ~np.isin(counts, (3, 4, 6, 7))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"a v line needs x y z [w] or x y z r g b [a], found {counts[k]} numbers",
                         path=path, line=L.v_no[k])
    starts = np.cumsum(counts) - counts
    pts = vals[starts[:, None] + np.arange(3)]
    colors = None
    has = counts >= 6
    if has.any():
        colors = np.full((len(counts), 3), np.nan)
        colors[has] = vals[starts[has, None] + np.arange(3, 6)]
        if np.nanmax(colors) > 1.0:  # some exporters write 0..255
            colors /= 255.0
        colors = np.clip(colors, 0.0, 1.0)
    return pts, colors


def _tex_points(L: _Lines, path):
    if not L.vt:
        return None
    vals, counts = numbers_per_line(L.vt, L.vt_no, "vt", path)
    bad = (counts < 1) | (counts > 3)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"a vt line needs u [v [w]], found {counts[k]} numbers", path=path, line=L.vt_no[k])
    starts = np.cumsum(counts) - counts
    uv = np.zeros((len(counts), 2))
    uv[:, 0] = vals[starts]
    two = counts >= 2
    uv[two, 1] = vals[starts[two] + 1]
    return uv


def _corners(L: _Lines, sizes: np.ndarray, path) -> tuple[np.ndarray, np.ndarray | None]:
    """1-based (or negative) vertex and texture indices of every corner; 0 for a missing vt."""
    joined = " " + " ".join(L.f)
    first = L.f[0].split()[0] if L.f[0].split() else ""
    style = "v" if "/" not in first else "v//n" if "//" in first else "v/t/n" if first.count("/") == 2 else "v/t"
    check, per, slash = _STYLES[style]
    n = int(sizes.sum())
    if check.fullmatch(joined):
        try:
            vals = np.array((joined.replace(slash, " ") if slash else joined).split(), dtype=np.int64)
        except OverflowError:
            vals = np.zeros(0, dtype=np.int64)
        if len(vals) == n * per:
            vals = vals.reshape(n, per)
            return vals[:, 0], (vals[:, 1] if style in ("v/t", "v/t/n") else None)
    vi, ti = [], []  # mixed styles: corner by corner, with the line of the first bad one
    for s, no in zip(L.f, L.f_no):
        for tok in s.split():
            parts = tok.split("/")
            try:
                v, t = int(parts[0]), int(parts[1]) if len(parts) > 1 and parts[1] else 0
                if max(abs(v), abs(t)) > 2**62 or len(parts) > 3:
                    raise ValueError
                vi.append(v), ti.append(t)
            except ValueError:
                raise InputError(f"expected a face corner v, v/vt, v//vn or v/vt/vn, found {tok!r}",
                                 path=path, line=no) from None
    return np.array(vi, dtype=np.int64), np.array(ti, dtype=np.int64)


def _absolute(idx: np.ndarray, n_before: np.ndarray, n_total: int, what: str, L: _Lines, sizes, path):
    """OBJ indices (1-based, or negative counting back from the line) -> 0-based."""
    out = np.where(idx < 0, np.repeat(n_before, sizes) + idx, idx - 1)
    bad = (idx == 0) | (out < 0) | (out >= n_total)
    if bad.any():
        k = int(np.argmax(bad))
        face = int(np.searchsorted(np.cumsum(sizes), k, side="right"))
        raise InputError(f"face refers to {what} {int(idx[k])}, but the file has {n_total} {what} lines"
                         f"{' before it' if idx[k] < 0 else ''}", path=path, line=L.f_no[face])
    return out


def parse_obj(text: str, path=None) -> ObjArrays:
    L = _classify(text)
    points, colors = _vertices(L, path)
    tex_points = _tex_points(L, path)
    sizes = np.array([len(s.split()) for s in L.f], dtype=np.int64)
    if len(sizes) and sizes.min() < 3:
        k = int(np.argmin(sizes))
        raise InputError(f"a face needs at least 3 corners, found {sizes[k]}", path=path, line=L.f_no[k])
    face_index = np.zeros(0, dtype=np.int64)
    tex_index = None
    if len(sizes):
        vi, ti = _corners(L, sizes, path)
        face_index = _absolute(vi, np.array(L.f_nv), len(points), "v", L, sizes, path)
        if ti is not None and tex_points is not None:
            missing = ti == 0
            tex_index = _absolute(np.where(missing, 1, ti), np.array(L.f_nvt), len(tex_points), "vt", L,
                                  sizes, path)
            tex_index[missing] = -1
    groups = sorted(L.groups, key=L.groups.get)
    return ObjArrays(points, colors, tex_points, sizes, face_index, tex_index,
                     np.array(L.f_group, dtype=np.int64), groups, np.array(L.f_mat, dtype=np.int64),
                     sorted(L.materials, key=L.materials.get), L.mtllib)
