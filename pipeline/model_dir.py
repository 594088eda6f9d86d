"""Finding and loading a personalized model: ``<name>.wrl`` + ``<name>.adt`` (DESIGN.md).

MODEL on the command line may be the model directory, its ``<name>.wrl`` (or ``.wrl.gz``,
``.wrz``) or its ``<name>.adt``; the other file must sit beside it with the same stem.  In a
directory holding several such pairs, the one named after the directory is the model.  The tables are
validated against the scene before anything is drawn.
"""

from __future__ import annotations

from pathlib import Path

from headmodel.errors import InputError

__all__ = ["load_model", "model_files"]

_FDT = ".fdt.wrl"        # the FaceDefTables export shares the folder and the .wrl suffix
_WRL_SUFFIXES = (".wrl", ".wrl.gz", ".wrz")


def model_files(path: str | Path) -> tuple[Path, Path, str]:
    """(wrl path, adt path, model name) for a model directory, .wrl or .adt; InputError
    naming what is missing or ambiguous."""
    path = Path(path)
    if path.is_dir():
        return _from_dir(path)
    if not path.exists():
        raise InputError("no such model (expected a model directory, <name>.wrl or <name>.adt)",
                         path=path)
    if path.name.endswith(_FDT):
        raise InputError(f"this is the FaceDefTables export; give the model's own "
                         f"{path.name[:-len(_FDT)]}.wrl or its directory", path=path)
    lower = path.name.lower()
    suffix = next((s for s in _WRL_SUFFIXES + (".adt",) if lower.endswith(s)), None)
    if suffix is None:
        raise InputError("expected a model directory, <name>.wrl or <name>.adt", path=path)
    stem = path.name[:-len(suffix)]
    if suffix == ".adt":
        wrl = next((path.with_name(stem + s) for s in _WRL_SUFFIXES
                    if path.with_name(stem + s).is_file()), path.with_name(stem + ".wrl"))
        adt, missing = path, wrl
    else:
        wrl, adt = path, path.with_name(stem + ".adt")
        missing = adt
    if not missing.is_file():
        raise InputError(f"the model's {missing.name} is missing beside it", path=path)
    return wrl, adt, stem


def _from_dir(d: Path) -> tuple[Path, Path, str]:
    wrls = sorted(p for p in d.glob("*.wrl") if not p.name.endswith(_FDT))
    pairs = [p for p in wrls if p.with_suffix(".adt").is_file()]
    own = [p for p in pairs if p.stem == d.resolve().name]
    if len(pairs) == 1 or own:
        p = own[0] if own else pairs[0]
        return p, p.with_suffix(".adt"), p.stem
    if len(pairs) > 1:
        names = ", ".join(p.stem for p in pairs)
        raise InputError(f"several models in this directory ({names}); give <name>.wrl", path=d)
    have = ", ".join(p.name for p in wrls) or "no .wrl file"
    raise InputError(f"not a model directory: expected <name>.wrl with <name>.adt (found {have})",
                     path=d)


def load_model(path: str | Path):
    """Read and validate a model.

    returns (Scene, ADT, base_dir, name): base_dir is the folder texture urls are relative
    to.  InputError for a missing, malformed or inconsistent model.
    """
    from headmodel import adt as adt_mod
    from headmodel.formats import vrml97

    wrl, adt_path, name = model_files(path)
    scene = vrml97.read(wrl)
    adt = adt_mod.read(adt_path)
    adt_mod.validate(adt, scene, path=adt_path)
    return scene, adt, wrl.parent, name
