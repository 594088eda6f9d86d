"""The MPEG-4 FAP table: 68 parameters with unit, direction and usable range.

Package data: ``headmodel/data/fap_table.csv`` (columns fap, name, unit, directionality,
positive_motion, group, fdp, greta_min, greta_max, description).  Names are resolved
through :func:`fap_number`, which also accepts numbers, the BIFS field spellings and
common misspellings seen in real files.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

__all__ = ["FAP", "fap_table", "fap_number", "fap_by_number", "VISEMES", "EXPRESSIONS",
           "viseme_number", "expression_number", "N_FAPS", "FAPU_NAMES"]

N_FAPS = 68
FAPU_NAMES = ("ES0", "IRISD0", "ENS0", "MNS0", "MW0")

# viseme ids 1..14 (0 = none), mpeg4-fba.md 1.4
VISEMES = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")
# expression ids 1..6 (0 = neutral)
EXPRESSIONS = ("neutral", "joy", "sadness", "anger", "fear", "disgust", "surprise")

# BIFS FAP-node field names and misspellings found in real files -> table name
_ALIASES = {
    "stretch_l_corner": "stretch_l_cornerlip",
    "stretch_r_corner": "stretch_r_cornerlip",
    "lower_b_lip_lm": "raise_b_lip_lm",
    "lower_b_lip_rm": "raise_b_lip_rm",
    "sqeeze_l_eyebrow": "squeeze_l_eyebrow",
    "sqeeze_r_eyebrow": "squeeze_r_eyebrow",
    "ef_sqeeze_l_eyebrow": "squeeze_l_eyebrow",
    "ef_sqeeze_r_eyebrow": "squeeze_r_eyebrow",
    "raise_l_cornerlib_o": "raise_l_cornerlip_o",
    "raise_r_cornerlib_o": "raise_r_cornerlip_o",
    "lower_t_midlip _o": "lower_t_midlip_o",
    "joy": "expression",
}


@dataclass(frozen=True)
class FAP:
    number: int
    name: str
    unit: str            # ES, IRISD, ENS, MNS, MW, AU or na
    bidirectional: bool
    positive_motion: str
    group: int
    fdp: str
    range_min: int | None
    range_max: int | None
    description: str

    @property
    def fapu(self) -> str | None:
        """The FAPU distance name (``MNS0`` ...) or None for AU / na."""
        return None if self.unit in ("AU", "na") else self.unit + "0"


@lru_cache(maxsize=1)
def fap_table() -> tuple[FAP, ...]:
    """All 68 FAPs, index k holds FAP k+1."""
    text = resources.files("headmodel").joinpath("data/fap_table.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    out = []
    for r in rows:
        out.append(FAP(
            number=int(r["fap"]), name=r["name"].strip(), unit=r["unit"].strip(),
            bidirectional=r["directionality"].strip() == "B",
            positive_motion=r["positive_motion"].strip(), group=int(r["group"]),
            fdp=r["fdp"].strip(),
            range_min=int(r["greta_min"]) if r["greta_min"].strip() else None,
            range_max=int(r["greta_max"]) if r["greta_max"].strip() else None,
            description=r["description"].strip(),
        ))
    assert [f.number for f in out] == list(range(1, N_FAPS + 1))
    return tuple(out)


@lru_cache(maxsize=1)
def _name_index() -> dict[str, int]:
    idx = {f.name: f.number for f in fap_table()}
    for alias, name in _ALIASES.items():
        if name in idx:
            idx.setdefault(alias, idx[name])
    return idx


def fap_number(name_or_number: str | int) -> int:
    """FAP number 1..68 from a number, a numeric string, a table name or an alias.

    Raises ValueError naming the unknown parameter.
    """
    if isinstance(name_or_number, int):
        if 1 <= name_or_number <= N_FAPS:
            return name_or_number
        raise ValueError(f"FAP number {name_or_number} out of range 1..{N_FAPS}")
    s = str(name_or_number).strip()
    if s.isdigit():
        return fap_number(int(s))
    key = s.lower()
    idx = _name_index()
    if key in idx:
        return idx[key]
    raise ValueError(f"unknown FAP {s!r} (expected a number 1..68 or a name such as open_jaw)")


def fap_by_number(n: int) -> FAP:
    return fap_table()[fap_number(n) - 1]


def viseme_number(name: str | int) -> int:
    """Viseme id 0..14 from id or name (``aa``, ``viseme_aa``, case-insensitive)."""
    if isinstance(name, int) or str(name).isdigit():
        v = int(name)
        if 0 <= v < len(VISEMES):
            return v
        raise ValueError(f"viseme id {v} out of range 0..{len(VISEMES) - 1}")
    key = str(name).strip().lower().removeprefix("viseme_")
    for i, v in enumerate(VISEMES):
        if v.lower() == key:
            return i
    raise ValueError(f"unknown viseme {name!r} (expected one of {', '.join(VISEMES[1:])})")


def expression_number(name: str | int) -> int:
    """Expression id 0..6 from id or name (``joy`` ...)."""
    if isinstance(name, int) or str(name).isdigit():
        v = int(name)
        if 0 <= v < len(EXPRESSIONS):
            return v
        raise ValueError(f"expression id {v} out of range 0..{len(EXPRESSIONS) - 1}")
    key = str(name).strip().lower()
    if key in EXPRESSIONS:
        return EXPRESSIONS.index(key)
    raise ValueError(f"unknown expression {name!r} (expected one of {', '.join(EXPRESSIONS[1:])})")
