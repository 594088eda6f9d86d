"""VRML 97 (``.wrl``): the neutral head's own format, read and written by hand.

Reading accepts what other tools write: Group, Transform, Switch / Anchor / Collision /
Billboard (read as Groups of all their children; ``whichChoice`` is ignored so every DEF name
stays reachable), Shape, Appearance, Material, ImageTexture, IndexedFaceSet, Coordinate,
TextureCoordinate, Normal (checked, not kept), Color (per-face or indexed colours become
per-vertex colours), WorldInfo, DEF/USE (USE shares the DEF'd object, as VRML means),
comments, commas, unbracketed single MF values, polygons of any size, a missing final -1.
PROTO and EXTERNPROTO declarations, their instances, ROUTEs and unknown nodes are skipped
with a :class:`VRMLWarning` naming them and their line.  Files may be gzip-compressed.
Every problem with the file is an :class:`InputError` with path, line and column.

Writing emits the plain subset (see :func:`dumps`); a named node met again is written as
``USE name``.  Floats are written exactly by default, so ``read(write(scene))`` gives the
same arrays, names, vertex order and polygons (quads stay quads).
"""

from __future__ import annotations

import gzip
import re
import warnings
import zlib
from pathlib import Path

from headmodel.atomic import atomic_write_bytes
from headmodel.errors import InputError
from headmodel.formats._vrml_lexer import VRMLWarning
from headmodel.formats._vrml_parser import parse_scene
from headmodel.formats._vrml_writer import scene_text
from headmodel.formats.meshdata import MeshData, as_scene, mesh_from_scene, resolve_texture
from headmodel.scenegraph import Scene

__all__ = ["read", "parse", "write", "dumps", "read_mesh", "VRMLWarning", "HEADER"]

HEADER = "#VRML V2.0 utf8"
_HEADER = re.compile(r"#VRML V2\.0 utf8(?=[ \t\r\n]|$)")


def parse(text: str, path=None) -> Scene:
    """The Scene in VRML 97 ``text``; ``path`` only names the file in messages (default ``<string>``)."""
    path = "<string>" if path is None else path
    if text.startswith("\ufeff"):
        text = text[1:]
    m = _HEADER.match(text)
    if m is None:
        raise _header_error(text.split("\n", 1)[0], path)
    return parse_scene(text, path, m.end())


def _header_error(first_line: str, path) -> InputError:
    found = first_line.strip()[:60]
    hint = ""
    if found.startswith("#VRML V1.0"):
        hint = " (VRML 1.0 is not supported)"
    elif found.startswith("#X3D") or found.startswith("#VRML V3") or found.startswith("#VRML V4"):
        hint = " (X3D classic encoding is not VRML 97)"
    shown = repr(found) if found else "an empty first line"
    return InputError(f"expected the header {HEADER!r} on the first line, found {shown}{hint}",
                      path=path, line=1, column=1)


def _load_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read the VRML file: {e.strerror or e}", path=path) from None
    if data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError, zlib.error) as e:
            raise InputError(f"corrupt gzip-compressed VRML file: {e}", path=path) from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if not data.startswith(HEADER.encode()):
        raise _header_error(data.split(b"\n", 1)[0].decode("utf-8", "replace"), path)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        warnings.warn(f"{path}:{line}: not valid UTF-8 (old exporters write Latin-1); "
                      "the undecodable bytes were replaced", VRMLWarning, stacklevel=3)
        return data.decode("utf-8", "replace")


def read(path) -> Scene:
    """The Scene in the VRML 97 file ``path`` (``.wrl``, or gzip-compressed ``.wrz``/``.wrl.gz``)."""
    path = Path(path)
    return parse(_load_text(path), path)


def read_mesh(path) -> MeshData:
    """All Shapes of the file in world coordinates, fan-triangulated, as one MeshData.

    returns MeshData: points (N, 3), faces (F, 3); colours and texture coordinates only if
    every Shape has them; ``texture`` the first ImageTexture url, resolved next to the file.
    """
    path = Path(path)
    mesh = mesh_from_scene(read(path))
    return resolve_texture(mesh, path)


def dumps(scene: Scene, extra_text: str | None = None, *, digits: int | None = None) -> str:
    """The VRML 97 text of ``scene``.

    ``#VRML V2.0 utf8``, a WorldInfo if the scene has a title or info, then the nested
    ``DEF name Transform { <non-default fields> children [...] }`` / ``Group`` / ``Shape {
    appearance Appearance { material Material {...} texture ImageTexture { url ".." } }
    geometry DEF name IndexedFaceSet { solid creaseAngle coord coordIndex texCoord
    texCoordIndex color } }``, then ``extra_text`` verbatim (e.g. PROTO declarations and
    FaceDefTables nodes).  ``digits`` None writes floats exactly (``repr``); an int writes
    ``%.<digits>g``.
    """
    return scene_text(scene, extra_text, digits)


def write(scene: Scene, path, *, extra_text: str | None = None, digits: int | None = None) -> None:
    """Write ``scene`` (a Scene, or anything :func:`as_scene` takes) to ``path`` atomically.

    A ``.wrz`` or ``.gz`` suffix writes gzip-compressed text.  For symmetry with the other
    format modules' ``write(path, data)``, the two arguments may also be given in that order.
    """
    if isinstance(scene, (str, Path)) and not isinstance(path, (str, Path)):
        scene, path = path, scene
    path = Path(path)
    data = scene_text(as_scene(scene), extra_text, digits, path).encode("utf-8")
    if path.suffix.lower() in (".wrz", ".gz"):
        data = gzip.compress(data, compresslevel=6, mtime=0)
    atomic_write_bytes(path, data)
