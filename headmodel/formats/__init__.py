"""Mesh and scene file formats, one module each, behind a registry keyed by file suffix.

=========  ===========================  ==========================  =====================
format     suffixes                     read                        write
=========  ===========================  ==========================  =====================
vrml97     .wrl .vrml .wrz .wrl.gz      Scene (names, polygons)     Scene, exact floats
obj        .obj                         Scene (a Shape per group)   Scene, exact floats
ply        .ply                         MeshData, own numpy reader  own, binary or ASCII
stl        .stl                         MeshData via pymeshlab      own, binary float32
off        .off                         MeshData, own reader        own, OFF / COFF text
gltf       .glb                         Scene (gltf_read)           Scene (gltf; with an
                                                                    ADT: gltf.write_glb)
=========  ===========================  ==========================  =====================

:func:`read_mesh` gives a :class:`MeshData` for every format (scene formats flattened to
world coordinates and triangulated); :func:`read_scene` a Scene for every format (flat
formats as one Shape DEF'd ``Mesh``); :func:`write_mesh` takes a Scene, Shape,
IndexedFaceSet, MeshData or (V, F) pair.  Heavy libraries load only when a file needs them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from headmodel.errors import InputError
from headmodel.formats import obj, off, ply, stl, vrml97
from headmodel.formats.meshdata import MeshData, as_mesh, as_scene, mesh_from_scene, scene_from_mesh
from headmodel.scenegraph import Scene

__all__ = ["Format", "MeshData", "register_format", "formats", "format_of", "read_mesh", "read_scene",
           "write_mesh", "as_mesh", "as_scene", "mesh_from_scene", "scene_from_mesh"]


@dataclass(frozen=True)
class Format:
    """read_mesh(path) -> MeshData; write(path, data, **options); read_scene(path) -> Scene or None."""

    name: str
    suffixes: tuple[str, ...]
    read_mesh: Callable
    write: Callable
    read_scene: Callable | None = None


_FORMATS: dict[str, Format] = {}


def register_format(name: str, suffixes, read_mesh: Callable, write: Callable,
                    read_scene: Callable | None = None) -> None:
    """Add (or replace) a format; ``suffixes`` lower case with the dot, e.g. ``[".wrl", ".wrl.gz"]``."""
    _FORMATS[name] = Format(name, tuple(s.lower() for s in suffixes), read_mesh, write, read_scene)


def formats() -> dict[str, Format]:
    """name -> Format, for every registered format."""
    return dict(_FORMATS)


def format_of(path) -> Format:
    """The Format for ``path``'s suffix (the longest registered one that ends the name)."""
    name = Path(path).name.lower()
    best = None
    for fmt in _FORMATS.values():
        for suffix in fmt.suffixes:
            if name.endswith(suffix) and len(name) > len(suffix) and (best is None or len(suffix) > len(best[1])):
                best = (fmt, suffix)
    if best is None:
        valid = ", ".join(sorted(s for f in _FORMATS.values() for s in f.suffixes))
        found = "".join(Path(path).suffixes) or "no suffix"
        raise InputError(f"unknown mesh format {found!r}; pick one of: {valid}", path=path)
    return best[0]


def _existing(path) -> Path:
    path = Path(path)
    if not path.exists():
        raise InputError("no such file", path=path)
    if not path.is_file():
        raise InputError("not a file", path=path)
    return path


def read_mesh(path) -> MeshData:
    """Any supported file as MeshData: points (N, 3), faces (F, 3) or None, colours, normals, uv."""
    fmt = format_of(path)
    return fmt.read_mesh(_existing(path))


def read_scene(path) -> Scene:
    """Any supported file as a Scene; flat formats become one Shape whose IndexedFaceSet is DEF ``Mesh``."""
    fmt = format_of(path)
    path = _existing(path)
    if fmt.read_scene is not None:
        return fmt.read_scene(path)
    return scene_from_mesh(fmt.read_mesh(path))


def write_mesh(path, data, **options) -> None:
    """Write ``data`` (Scene, Shape, IndexedFaceSet, MeshData or (V, F)) in the format of ``path``'s suffix.

    ``options`` go to the format's writer (e.g. ``binary=False`` for PLY, ``extra_text`` for VRML).
    """
    fmt = format_of(path)
    if isinstance(data, tuple):
        data = as_mesh(data)
    fmt.write(Path(path), data, **options)


def _write_vrml(path, data, **options) -> None:
    vrml97.write(as_scene(data), path, **options)


register_format("vrml97", [".wrl", ".vrml", ".wrz", ".wrl.gz"], vrml97.read_mesh, _write_vrml, vrml97.read)
register_format("obj", [".obj"], obj.read_mesh, obj.write, obj.read)
register_format("ply", [".ply"], ply.read, ply.write)
register_format("stl", [".stl"], stl.read, stl.write)
register_format("off", [".off"], off.read, off.write)


# glTF loads the ADT evaluation it exports, so it is imported when a .glb is met
def _read_glb_scene(path) -> Scene:
    from headmodel.formats import gltf_read

    return gltf_read.read_scene(path)


def _read_glb_mesh(path) -> MeshData:
    return mesh_from_scene(_read_glb_scene(path))


def _write_glb(path, data, **options) -> None:
    from headmodel.formats import gltf

    gltf.write_glb(path, as_scene(data), **options)


register_format("gltf", [".glb"], _read_glb_mesh, _write_glb, _read_glb_scene)
