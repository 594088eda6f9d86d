"""A PLY reader of our own: header, then every element as numpy arrays.

Why not open3d or pymeshlab: while fuzzing, both crashed the whole process (segmentation
fault, buffer overflow abort) on corrupt binary PLY files, and open3d silently shifts
values after a bad ASCII number.  Here every element is one ``np.frombuffer`` (binary) or
one slice of the token array (ASCII) when its lists all have the same length, which is
what scanners and our writer produce; mixed polygon sizes fall back to a record loop.
Anything inconsistent is an InputError naming the file and what is wrong.
"""

from __future__ import annotations

import re
import struct
from typing import NamedTuple

import numpy as np

from headmodel.errors import InputError

__all__ = ["Element", "PlyHeader", "read_header", "read_elements"]

_NP = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2", "ushort": "u2",
       "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4",
       "double": "f8", "float64": "f8"}
_STRUCT = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I", "f4": "f", "f8": "d"}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_END = re.compile(rb"end_header[ \t]*\r?\n")
_NOT_NUMBER = re.compile(rb"[^0-9eE+\-. \t\r\n]")


class Prop(NamedTuple):
    name: str
    type: str  # numpy code, e.g. 'f4'
    count_type: str | None  # list length type for list properties


class Element(NamedTuple):
    name: str
    count: int
    props: list


class PlyHeader(NamedTuple):
    format: str
    elements: list
    size: int  # bytes of the header
    comments: list


def read_header(data: bytes, path=None) -> PlyHeader:
    """Parse and check a PLY header (the first bytes of the file)."""
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r\n")):
        found = data[:20].decode("latin-1").split("\n")[0]
        raise InputError(f"not a PLY file: expected 'ply' on the first line, found {found!r}", path=path, line=1)
    m = _END.search(data, 0, 1 << 20)
    if m is None:
        raise InputError("PLY header has no 'end_header' line", path=path)
    fmt, elements, comments = None, [], []
    for no, line in enumerate(data[: m.start()].decode("latin-1").splitlines()[1:], 2):
        w = line.split()
        if not w or w[0] == "obj_info":
            continue
        if w[0] == "comment":
            comments.append(line.strip()[len("comment"):].strip())
        elif w[0] == "format" and len(w) == 3 and w[1] in _FORMATS:
            fmt = w[1]
        elif w[0] == "element" and len(w) == 3 and w[2].isascii() and w[2].isdigit():
            elements.append(Element(w[1], int(w[2]), []))
        elif w[0] == "property" and elements and len(w) == 3 and w[1] in _NP:
            elements[-1].props.append(Prop(w[2], _NP[w[1]], None))
        elif w[0] == "property" and elements and len(w) == 5 and w[1] == "list" and w[2] in _NP and w[3] in _NP:
            elements[-1].props.append(Prop(w[4], _NP[w[3]], _NP[w[2]]))
        else:
            raise InputError(f"unexpected PLY header line {line.strip()!r}", path=path, line=no)
    for el in elements:
        names = [p.name for p in el.props]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise InputError(f"PLY element {el.name!r} declares property {dup!r} twice", path=path)
    if fmt is None:
        raise InputError("PLY header has no valid 'format' line (ascii, binary_little_endian or "
                         "binary_big_endian)", path=path)
    return PlyHeader(fmt, elements, m.end(), comments)


def read_elements(data: bytes, h: PlyHeader, path) -> dict:
    """element name -> {property: (count,) array, or (sizes (count,), flat (sum,)) for lists}."""
    if h.format == "ascii":
        return _ascii(data, h, path)
    return _binary(data, h, _FORMATS[h.format], path)


# -- binary ------------------------------------------------------------------------------------
def _binary(data: bytes, h: PlyHeader, e: str, path) -> dict:
    out, pos = {}, h.size
    for el in h.elements:
        out[el.name], pos = _binary_element(data, pos, el, e, path)
    return out


def _truncated(el: Element, path) -> InputError:
    return InputError(f"PLY file is truncated in element {el.name!r} ({el.count} records announced)", path=path)


def _binary_element(data: bytes, pos: int, el: Element, e: str, path):
    # Lengths of the first record's lists; if all records share them, one frombuffer reads all.
    fields, probe = [], pos  # field names p<i> / n<i>: property names need not be identifiers
    for i, p in enumerate(el.props):
        if p.count_type is None:
            fields.append((f"p{i}", e + p.type))
            probe += np.dtype(p.type).itemsize
        else:
            if el.count == 0:
                break
            if probe + np.dtype(p.count_type).itemsize > len(data):
                raise _truncated(el, path)
            k = int(np.frombuffer(data, e + p.count_type, 1, probe)[0])
            fields += [(f"n{i}", e + p.count_type), (f"p{i}", e + p.type, (k,))]
            probe += np.dtype(p.count_type).itemsize + k * np.dtype(p.type).itemsize
    if el.count == 0:
        return {p.name: np.zeros(0) for p in el.props}, pos
    if probe > len(data):
        raise _truncated(el, path)
    dt = np.dtype(fields)
    if pos + el.count * dt.itemsize <= len(data):
        rec = np.frombuffer(data, dt, el.count, pos)
        lists = [i for i, p in enumerate(el.props) if p.count_type is not None]
        if all(np.all(rec[f"n{i}"] == rec[f"p{i}"].shape[1]) for i in lists):
            cols = {}
            for i, p in enumerate(el.props):
                v = rec[f"p{i}"]
                cols[p.name] = v.copy() if p.count_type is None else (
                    np.full(el.count, v.shape[1], dtype=np.int64), v.reshape(-1).copy())
            return cols, pos + el.count * dt.itemsize
    return _binary_records(data, pos, el, e, path)


def _binary_records(data: bytes, pos: int, el: Element, e: str, path):
    """Record by record, for lists of varying length."""
    vals = {p.name: [] for p in el.props}
    sizes = {p.name: [] for p in el.props if p.count_type is not None}
    units = {t: struct.Struct(e + _STRUCT[t]) for t in _STRUCT}
    try:
        for _ in range(el.count):
            for p in el.props:
                if p.count_type is None:
                    vals[p.name].append(units[p.type].unpack_from(data, pos)[0])
                    pos += units[p.type].size
                else:
                    k = units[p.count_type].unpack_from(data, pos)[0]
                    pos += units[p.count_type].size
                    if k < 0:
                        raise InputError(f"negative list length {k} in PLY element {el.name!r}", path=path)
                    if pos + k * units[p.type].size > len(data):
                        raise struct.error
                    vals[p.name].extend(struct.unpack_from(f"{e}{k}{_STRUCT[p.type]}", data, pos))
                    sizes[p.name].append(k)
                    pos += k * units[p.type].size
    except struct.error:
        raise _truncated(el, path) from None
    return _columns(el, vals, sizes), pos


def _columns(el: Element, vals: dict, sizes: dict) -> dict:
    cols = {}
    for p in el.props:
        a = np.array(vals[p.name], dtype=p.type)
        cols[p.name] = a if p.count_type is None else (np.array(sizes[p.name], dtype=np.int64), a)
    return cols


# -- ASCII -------------------------------------------------------------------------------------
def _ascii(data: bytes, h: PlyHeader, path) -> dict:
    body = data[h.size:]
    bad = _NOT_NUMBER.search(body)
    if bad is not None:
        line = data.count(b"\n", 0, h.size + bad.start()) + 1
        word = body[bad.start():].split()[0].decode("latin-1")[:20]
        raise InputError(f"expected a number in the PLY body, found {word!r}", path=path, line=line)
    try:
        tok = np.array(body.split(), dtype=np.float64)
    except ValueError:
        raise InputError("the PLY body holds a malformed number", path=path) from None
    if not np.isfinite(tok).all():
        raise InputError("the PLY body holds a number out of range", path=path)
    out, pos = {}, 0
    for el in h.elements:
        out[el.name], pos = _ascii_element(tok, pos, el, path)
    return out


def _ascii_element(tok: np.ndarray, pos: int, el: Element, path):
    if el.count == 0:
        return {p.name: np.zeros(0) for p in el.props}, pos
    width, probe = [], pos  # tokens per property in the first record
    for p in el.props:
        if probe >= len(tok):
            raise _truncated(el, path)
        k = 1 if p.count_type is None else int(tok[probe]) + 1
        if k < 1:
            raise InputError(f"negative list length in PLY element {el.name!r}", path=path)
        width.append(k)
        probe += k
    n = sum(width)
    if pos + el.count * n <= len(tok):
        block = tok[pos: pos + el.count * n].reshape(el.count, n)
        starts = np.cumsum(width) - width
        lists = [(s, w) for p, s, w in zip(el.props, starts, width) if p.count_type is not None]
        if all(np.all(block[:, s] == w - 1) for s, w in lists):
            cols = {}
            for p, s, w in zip(el.props, starts, width):
                if p.count_type is None:
                    cols[p.name] = _cast(block[:, s], p, el, path)
                else:
                    cols[p.name] = (np.full(el.count, w - 1, dtype=np.int64), _cast(block[:, s + 1: s + w], p, el, path))
            return cols, pos + el.count * n
    return _ascii_records(tok, pos, el, path)


def _ascii_records(tok: np.ndarray, pos: int, el: Element, path):
    vals = {p.name: [] for p in el.props}
    sizes = {p.name: [] for p in el.props if p.count_type is not None}
    t = tok.tolist()
    try:
        for _ in range(el.count):
            for p in el.props:
                if p.count_type is None:
                    vals[p.name].append(t[pos])
                    pos += 1
                else:
                    k = int(t[pos])
                    if k < 0 or pos + 1 + k > len(t):
                        raise IndexError
                    vals[p.name].extend(t[pos + 1: pos + 1 + k])
                    sizes[p.name].append(k)
                    pos += 1 + k
    except IndexError:
        raise _truncated(el, path) from None
    cols = {}
    for p in el.props:
        a = _cast(np.array(vals[p.name]), p, el, path)
        cols[p.name] = a if p.count_type is None else (np.array(sizes[p.name], dtype=np.int64), a)
    return cols, pos


def _cast(a: np.ndarray, p: Prop, el: Element, path) -> np.ndarray:
    """ASCII values to the declared type; an integer property must hold integers."""
    a = a.reshape(-1)
    if p.type[0] in "iu":
        if a.size and not np.all(a == np.round(a)):
            raise InputError(f"PLY property {p.name!r} of {el.name!r} is an integer type but holds a fraction",
                             path=path)
        return a.astype(np.int64)
    return a
