"""Random FAP vectors for the export tests: every parameter over 1.5x the range its tables
define (past the outermost borders, where the ADT extrapolates), head and eye rotations
over +-0.6 rad, visemes and expressions over their intensities (the same one in both
selectors sometimes)."""

from __future__ import annotations

import numpy as np

from headmodel import adt as adt_mod
from headmodel.adt import ADT
from headmodel.fap_values import FAPValues
from headmodel.formats import vrml97
from headmodel.generic import generic_dir

ROTATION_AU = 60000            # 0.6 rad: a wide head turn or eye look
TOL_MM = 1e-3                  # an exported pose against `headforge pose`, at every vertex


def generic_model():
    """(scene, ADT): the generic head the package ships, the export tests' model."""
    return vrml97.read(generic_dir() / "generic_head.wrl"), adt_mod.read(generic_dir() / "generic_head.adt")


def fap_ranges(adt: ADT) -> np.ndarray:
    """(68, 2) amplitude range per FAP: 1.5x its tables' outer borders, else +-ROTATION_AU."""
    r = np.tile([-ROTATION_AU, ROTATION_AU], (68, 1)).astype(np.float64)
    for t in adt.tables:
        if t.fap >= 3 and t.meshes:
            lo = min(int(m.borders[0]) for m in t.meshes)
            hi = max(int(m.borders[-1]) for m in t.meshes)
            r[t.fap - 1] = [1.5 * min(lo, -hi if lo == 0 else lo), 1.5 * hi]
    return r


def random_values(adt: ADT, rng: np.random.Generator) -> FAPValues:
    r = fap_ranges(adt)
    low = rng.uniform(r[:, 0], r[:, 1])
    vis = [rng.integers(0, 15), rng.integers(0, 15), rng.uniform(0, 63)]
    e1 = rng.integers(0, 7)
    exp = [e1, rng.uniform(0, 80), rng.choice([e1, rng.integers(0, 7)]), rng.uniform(0, 63)]
    return FAPValues(low=low, viseme=vis, expression=exp)


def shape_weight(custom: dict, fv) -> float:
    """A player's weight from a USD BlendShape's customData alone (fv: headmodel FAPValues)."""
    from headmodel.faps import expression_number, viseme_number

    if "fap" in custom:
        amp = fv.low[int(custom["fap"]) - 1]
    elif "viseme" in custom:
        s = viseme_number(custom["viseme"])
        amp = fv.viseme[2] * (fv.viseme[0] == s) + (63 - fv.viseme[2]) * (fv.viseme[1] == s)
    else:
        s = expression_number(custom["expression"])
        amp = fv.expression[1] * (fv.expression[0] == s) + fv.expression[3] * (fv.expression[2] == s)
    sign = 1.0 if custom["side"] == "positive" else -1.0
    return max(sign * amp, 0.0) / custom["reach"]
