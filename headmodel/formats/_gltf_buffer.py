"""The GLB container: one binary buffer, its bufferViews and accessors; reading them back.

glTF 2.0 binary layout: a 12-byte header (magic ``glTF``, version 2, length), a JSON chunk
padded with spaces and a BIN chunk padded with zeros, both to 4 bytes.
"""

from __future__ import annotations

import json
import struct

import numpy as np

FLOAT, USHORT, UINT = 5126, 5123, 5125
_NUMPY = {5120: np.int8, 5121: np.uint8, 5122: np.int16, USHORT: np.uint16, UINT: np.uint32, FLOAT: np.float32}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


class GlbBuffer:
    """Collects the binary chunk and the bufferViews / accessors that index it."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.size = 0
        self.buffer_views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data: bytes, *, target: int | None = None, stride: int | None = None) -> int:
        """Append ``data`` (4-byte aligned) as a bufferView; its index."""
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\0" * pad)
            self.size += pad
        bv = {"buffer": 0, "byteOffset": self.size, "byteLength": len(data)}
        if target is not None:
            bv["target"] = target
        if stride is not None:
            bv["byteStride"] = stride
        self.chunks.append(data)
        self.size += len(data)
        self.buffer_views.append(bv)
        return len(self.buffer_views) - 1

    def accessor(self, array: np.ndarray, *, target: int | None = None, min_max: bool = False,
                 component: int = FLOAT) -> int:
        """A dense accessor over ``array`` (N,) or (N, k); its index."""
        a = np.ascontiguousarray(array, dtype=_NUMPY[component])
        width = 1 if a.ndim == 1 else a.shape[1]
        acc = {"bufferView": self.view(a.tobytes(), target=target), "componentType": component,
               "count": int(len(a)), "type": _TYPES[width]}
        if min_max:
            self._min_max(acc, a.reshape(len(a), width))
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def sparse_accessor(self, count: int, indices: np.ndarray, values: np.ndarray) -> int:
        """A VEC3 float accessor of ``count`` zeros with ``values`` (M, 3) at ``indices`` (M,)
        (strictly increasing); min / max over all ``count`` elements, as the spec asks."""
        v = np.ascontiguousarray(values, dtype=np.float32).reshape(-1, 3)
        acc = {"componentType": FLOAT, "count": int(count), "type": "VEC3"}
        full = v if len(v) == count else np.concatenate([v, np.zeros((1, 3), np.float32)])
        if len(v):
            comp = USHORT if count <= 65535 else UINT
            idx = np.ascontiguousarray(indices, dtype=_NUMPY[comp])
            acc["sparse"] = {"count": int(len(v)),
                             "indices": {"bufferView": self.view(idx.tobytes()), "componentType": comp},
                             "values": {"bufferView": self.view(v.tobytes())}}
        self._min_max(acc, full if len(v) else np.zeros((1, 3), np.float32))
        self.accessors.append(acc)
        return len(self.accessors) - 1

    @staticmethod
    def _min_max(acc: dict, a: np.ndarray) -> None:
        acc["min"] = [float(x) for x in a.min(axis=0)]
        acc["max"] = [float(x) for x in a.max(axis=0)]

    def glb(self, document: dict) -> bytes:
        """The .glb bytes of ``document`` (its buffers / bufferViews / accessors filled in)."""
        binary = b"".join(self.chunks)
        binary += b"\0" * ((-len(binary)) % 4)
        doc = dict(document)
        if binary:
            doc["buffers"] = [{"byteLength": len(binary)}]
            doc["bufferViews"] = self.buffer_views
        if self.accessors:
            doc["accessors"] = self.accessors
        text = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
        text += b" " * ((-len(text)) % 4)
        chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
        if binary:
            chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
        return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def parse_glb(data: bytes) -> tuple[dict, bytes]:
    """(JSON document, BIN chunk) of .glb bytes; ValueError saying what is wrong."""
    if len(data) < 20 or data[:4] != b"glTF":
        raise ValueError("not a binary glTF file (no 'glTF' magic)")
    version, length = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise ValueError(f"glTF version {version}, expected 2")
    if length > len(data):
        raise ValueError(f"truncated: header says {length} bytes, the file has {len(data)}")
    pos, doc, binary = 12, None, b""
    while pos + 8 <= length:
        n, kind = struct.unpack_from("<II", data, pos)
        body = data[pos + 8:pos + 8 + n]
        if len(body) != n:
            raise ValueError("truncated chunk")
        if kind == 0x4E4F534A:
            try:
                doc = json.loads(body.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                raise ValueError(f"the JSON chunk does not parse ({e})") from None
        elif kind == 0x004E4942 and not binary:
            binary = body
        pos += 8 + n
    if not isinstance(doc, dict):
        raise ValueError("no JSON chunk")
    return doc, binary


def view_bytes(doc: dict, binary: bytes, index: int) -> bytes:
    bv = doc["bufferViews"][index]
    if bv.get("buffer", 0) != 0:
        raise ValueError("only the GLB's own buffer 0 is supported")
    start = bv.get("byteOffset", 0)
    return binary[start:start + bv["byteLength"]]


def read_accessor(doc: dict, binary: bytes, index: int) -> np.ndarray:
    """Accessor ``index`` as an (N,) or (N, k) array (sparse values applied; float64 for
    float data)."""
    acc = doc["accessors"][index]
    dtype = np.dtype(_NUMPY[acc["componentType"]])
    width, count = _WIDTH[acc["type"]], acc["count"]
    if "bufferView" in acc:
        bv = doc["bufferViews"][acc["bufferView"]]
        raw = view_bytes(doc, binary, acc["bufferView"])
        stride = bv.get("byteStride", width * dtype.itemsize)
        off = acc.get("byteOffset", 0)
        rows = [np.frombuffer(raw, dtype=dtype, count=width, offset=off + i * stride) for i in range(count)] \
            if stride != width * dtype.itemsize else None
        a = np.stack(rows) if rows is not None else np.frombuffer(raw, dtype=dtype, count=count * width,
                                                                   offset=off).reshape(count, width)
        a = a.copy()
    else:
        a = np.zeros((count, width), dtype=dtype)
    sparse = acc.get("sparse")
    if sparse:
        si = sparse["indices"]
        idx = np.frombuffer(view_bytes(doc, binary, si["bufferView"]), dtype=_NUMPY[si["componentType"]],
                            count=sparse["count"], offset=si.get("byteOffset", 0))
        sv = sparse["values"]
        vals = np.frombuffer(view_bytes(doc, binary, sv["bufferView"]), dtype=dtype,
                             count=sparse["count"] * width, offset=sv.get("byteOffset", 0))
        a[idx.astype(np.int64)] = vals.reshape(-1, width)
    if acc.get("normalized") and dtype.kind in "ui":
        a = np.maximum(a.astype(np.float64) / np.iinfo(dtype).max, -1.0)   # glTF's normalized integers
    elif dtype == np.float32:
        a = a.astype(np.float64)
    return a[:, 0] if width == 1 else a
