"""The family of generic tables a capture's fit may move (a MotionPrior): the captured parameter's
own table in bands, the related low-level tables, and for an expression or viseme its low-level
parts (adt_synthesis.prior_components) or for a lone table its wider copy
(adt_synthesis.prior_widen)."""

from __future__ import annotations


import numpy as np

from adt_synthesis.prior_components import add_parts
from adt_synthesis.prior_fit import MotionPrior
from adt_synthesis.prior_patterns import BANDS, band_weights, face_mesh, fits, related_members
from adt_synthesis.prior_widen import add_wide
from headmodel.adt import fapu_scale

__all__ = ["motion_prior"]


def motion_prior(generic, fap: int, name: str | None, amplitude: float, base: np.ndarray,
                 fapu: dict, related: bool = True, bands: int | None = None) -> MotionPrior | None:
    """The family around the generic table of (fap, name) at ``amplitude``.

    generic : the generic head's ADT; base (V, 3) the fitted neutral's local Face points
    fapu    : the fitted model's FAPU distances (tables are per FAP unit, so they scale)
    None when the generic ADT has no Face table for the parameter.
    """
    bands = BANDS if bands is None else bands
    table = generic.table(fap, name if fap in (1, 2) else None)
    own = face_mesh(table)
    if own is None:
        return None
    members = related_members(generic, table, own, len(base)) if related else [(table, own)]
    if not fits(own, len(base)):
        return None
    tables, names = [], []
    for t, m in members:
        for h in band_weights(m, bands):
            tables.append((m.borders, m.vertices, m.displacements * h[:, None, None], fapu_scale(fapu, t.fap)))
            names.append(t.name)
    x0 = np.zeros(len(tables))
    x0[:bands] = amplitude
    prior = MotionPrior(np.asarray(base, float), tables, x0, names, own=bands)
    if related:                       # an expression or viseme: its low-level parts too
        add_parts(prior, generic, table, own, amplitude, fapu, [t for t, _ in members])
        if len(members) == 1:         # a table alone may move a wider patch on this person
            add_wide(prior, own, fapu_scale(fapu, fap) if fap >= 3 else None)
    return prior
