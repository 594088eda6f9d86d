"""The MakeHuman assets the synthetic subjects are made of: shape targets and joints.

The assets (CC0) are vendored as package data (``headmodel/data/makehuman``, see
:func:`headmodel.resources.makehuman_dir`), or where ``HEADFORGE_MAKEHUMAN`` points.  A ``.target`` file is ``index dx dy dz`` lines in base.obj's
decimetres (index 0-based into base.obj's ``v`` lines); joints are the centres of the small
``joint-*`` cubes of base.obj, whose 8 vertices the targets move like any other.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from headmodel.errors import InputError
from headmodel.resources import makehuman_dir

__all__ = ["assets_root", "read_target", "Slider", "identity_sliders", "expression_unit",
           "joint_cubes", "base_groups", "base_vertices", "IDENTITY_REGIONS", "N_BASE"]

IDENTITY_REGIONS = ("head", "forehead", "eyebrows", "eyes", "nose", "cheek", "mouth", "chin", "ears", "neck")
N_BASE = 19158
# suffix pairs that form one signed slider (negative side first)
_PAIRS = (("-decr", "-incr"), ("-down", "-up"), ("-in", "-out"), ("-backward", "-forward"),
          ("-angle-in", "-angle-out"), ("-angle-down", "-angle-up"), ("-concave", "-convex"),
          ("-uncompress", "-compress"))


def assets_root(root: str | Path | None = None) -> Path:
    """The MakeHuman asset folder (with ``targets/`` and ``3dobjs/base.obj``)."""
    if root is None:
        root = makehuman_dir()
    root = Path(root)
    if not (root / "targets").is_dir() or not (root / "3dobjs" / "base.obj").is_file():
        raise InputError("MakeHuman assets not found (need targets/ and 3dobjs/base.obj; "
                         "set HEADFORGE_MAKEHUMAN or pass --makehuman)", path=root)
    return root


@lru_cache(maxsize=1024)
def read_target(path: str) -> tuple[np.ndarray, np.ndarray]:
    """A .target file -> (index (k,) int64, offset (k, 3) float64 decimetres)."""
    rows = [ln for ln in Path(path).read_text(encoding="utf-8").splitlines()
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    a = np.array(" ".join(rows).split(), dtype=np.float64).reshape(-1, 4)
    return a[:, 0].astype(np.int64), a[:, 1:]


@dataclass(frozen=True)
class Slider:
    """One identity control: weight w < 0 applies ``neg`` with |w|, w > 0 applies ``pos``.

    A lone target (no pair) has neg None and takes weights in [0, 1].
    """

    name: str
    region: str
    pos: str
    neg: str | None = None


@lru_cache(maxsize=4)
def identity_sliders(root: str) -> tuple[Slider, ...]:
    """Every identity slider of the ten head regions, sorted by name (stable across runs)."""
    out = []
    for region in IDENTITY_REGIONS:
        files = sorted(p.name for p in (Path(root) / "targets" / region).glob("*.target"))
        stems = {f[:-7] for f in files}
        used = set()
        for stem in sorted(stems):
            if stem in used:
                continue
            for neg, pos in _PAIRS:
                if stem.endswith(neg) and stem[: -len(neg)] + pos in stems:
                    base = stem[: -len(neg)]
                    out.append(Slider(base, region, _tp(root, region, base + pos), _tp(root, region, stem)))
                    used |= {stem, base + pos}
                    break
        for stem in sorted(stems - used):
            if any(stem.endswith(pos) and stem[: -len(pos)] + neg in stems for neg, pos in _PAIRS):
                continue
            out.append(Slider(stem, region, _tp(root, region, stem)))
    return tuple(sorted(out, key=lambda s: s.name))


def _tp(root: str, region: str, stem: str) -> str:
    return str(Path(root) / "targets" / region / f"{stem}.target")


def expression_unit(root: str | Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """An expression unit (``mouth-open`` ...) -> (index (k,), offset (k, 3) dm)."""
    p = Path(root) / "targets" / "expression" / "units" / "caucasian" / f"{name}.target"
    if not p.is_file():
        raise InputError(f"no expression unit {name!r}", path=p)
    return read_target(str(p))


@lru_cache(maxsize=2)
def base_groups(root: str) -> dict[str, np.ndarray]:
    """base.obj group name ('helper-lower-teeth', 'joint-jaw', ...) -> sorted vertex indices."""
    out: dict[str, set] = {}
    current = None
    with open(Path(root) / "3dobjs" / "base.obj", encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("g "):
                current = line.split()[1] if len(line.split()) > 1 else None
            elif current is not None and line.startswith("f "):
                out.setdefault(current, set()).update(int(t.split("/")[0]) - 1 for t in line.split()[1:])
    return {k: np.array(sorted(v), dtype=np.int64) for k, v in out.items()}


def joint_cubes(root: str) -> dict[str, np.ndarray]:
    """Joint name ('jaw', 'mouth', 'l-eye', ...) -> (8,) int64 base.obj indices of its cube."""
    return {k[6:]: v for k, v in base_groups(root).items() if k.startswith("joint-")}


@lru_cache(maxsize=2)
def base_vertices(root: str) -> np.ndarray:
    """(N_BASE, 3) float64 base.obj vertices, decimetres."""
    with open(Path(root) / "3dobjs" / "base.obj", encoding="utf-8") as fh:
        vs = [ln[2:] for ln in fh if ln.startswith("v ")]
    return np.array(" ".join(vs).split(), dtype=np.float64).reshape(-1, 3)
