"""Finding and loading a personalized model: ``<name>.wrl`` + ``<name>.adt`` (DESIGN.md).

MODEL on the command line may be the model directory, its ``<name>.wrl`` (or ``.wrl.gz``,
``.wrz``) or its ``<name>.adt``; the other file must sit beside it with the same stem.  A
directory is resolved by, in order: the one ``.wrl`` with a same-stem ``.adt`` beside it, the
model ``metrics.json`` names (``subject``: a build names its files after the subject), the
``.wrl`` named after the directory, the directory's only ``.wrl``.  Users save posed heads
(``headforge pose -o model/p1.wrl``) into the model folder, so a bare count of ``.wrl`` files
cannot be the rule.  ``*.fdt.wrl`` never counts.  The tables are validated against the
scene before anything is drawn.
"""

from __future__ import annotations

from pathlib import Path

from headmodel.errors import InputError
import json
from headmodel import adt as adt_mod
from headmodel.formats import vrml97

__all__ = ["load_model", "model_files", "model_wrl", "metrics_name"]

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


def model_wrl(path: str | Path) -> Path:
    """The ``.wrl`` of a model given as that file or its directory, for commands that need
    only the scene (``show``, ``evaluate``): no ``.adt`` is required.  InputError otherwise."""
    path = Path(path)
    if not path.exists():
        raise InputError("no such file or directory", path=path)
    if path.is_file():
        if not path.name.lower().endswith(_WRL_SUFFIXES):
            raise InputError("not a model: expected a .wrl file or a model directory", path=path)
        return path
    wrls = _dir_wrls(path)
    chosen = _pick(path, wrls)
    if chosen is not None:
        return chosen
    if len(wrls) == 1:
        return wrls[0]
    if not wrls:
        raise InputError("not a model directory: it holds no .wrl file", path=path)
    raise InputError(f"several .wrl files and none is the model (no single <name>.wrl with "
                     f"<name>.adt, no metrics.json naming one, none named "
                     f"{path.resolve().name}.wrl): {', '.join(p.name for p in wrls)}; "
                     "give <name>.wrl", path=path)


def _dir_wrls(d: Path) -> list[Path]:
    return sorted(p for p in d.glob("*.wrl") if not p.name.endswith(_FDT))


def metrics_name(d: str | Path) -> str | None:
    """The model name a build recorded in folder ``d``'s ``metrics.json`` (``subject``; a
    build names its files after it), or None; an unreadable file is left for whoever reads
    it for its numbers to report."""

    try:
        name = json.loads((Path(d) / "metrics.json").read_text()).get("subject")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) and name else None


def _pick(d: Path, wrls: list[Path], pairs_only: bool = False) -> Path | None:
    """The model among ``wrls`` by the module's order of rules, or None when they do not
    decide it; with ``pairs_only`` every rule looks only at .wrl files with their .adt."""
    pairs = [p for p in wrls if p.with_suffix(".adt").is_file()]
    if len(pairs) == 1:
        return pairs[0]
    pool = pairs if pairs_only else wrls
    for stem in (metrics_name(d), d.resolve().name):
        hit = [p for p in pool if p.stem == stem]
        if stem and hit:
            return hit[0]
    return None


def _from_dir(d: Path) -> tuple[Path, Path, str]:
    wrls = _dir_wrls(d)
    pairs = [p for p in wrls if p.with_suffix(".adt").is_file()]
    p = _pick(d, wrls, pairs_only=True)
    if p is not None:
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

    wrl, adt_path, name = model_files(path)
    scene = vrml97.read(wrl)
    adt = adt_mod.read(adt_path)
    adt_mod.validate(adt, scene, path=adt_path)
    return scene, adt, wrl.parent, name
