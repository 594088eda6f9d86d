"""A wider copy of a generic table as one more member of a capture's prior family.

A generic table moves the patch the generic head's muscle moves; a person's may move a
wider one (a cheek lift that carries the whole cheek, not a patch under the eye).  The
family's bands (:func:`adt_synthesis.prior_fit._bands`) only reweight the table inside its
own vertices; the wider copy is the table's motion spread over the skin around it
(Gaussian-weighted mean over the neutral's vertices, zero motion counting), rescaled to the
same largest motion, so the fit can trade some of the narrow motion for the wide one.
"""

from __future__ import annotations

import numpy as np

from adt_synthesis.prior_fit import fit_prior
from dataclasses import replace

__all__ = ["widened", "add_wide", "fit_wide", "WIDEN_MM", "WIDE_SHARE"]

# Gaussian scale of the spread (mm on the neutral); the reach is 2.5 times it
WIDEN_MM = 15.0


def widened(borders: np.ndarray, vertices: np.ndarray, D: np.ndarray, base: np.ndarray,
            sigma_mm: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (W,), displacements (W, B-1, 3)) of the table (borders (B,), vertices (M,),
    D (M, B-1, 3)) spread over base (V, 3) with a Gaussian of ``sigma_mm``, each interval's
    field rescaled to the original's largest motion; ``sigma_mm`` None: WIDEN_MM."""
    from scipy.spatial import cKDTree

    sigma_mm = WIDEN_MM if sigma_mm is None else float(sigma_mm)
    tree = cKDTree(base)
    reach = 2.5 * sigma_mm
    near = np.unique(np.concatenate([np.asarray(b, np.int64) for b in tree.query_ball_point(base[vertices], reach)]
                                    + [np.asarray(vertices, np.int64)]))
    full = np.zeros((len(base),) + D.shape[1:])
    full[vertices] = D
    out = np.zeros((len(near),) + D.shape[1:])
    for i, nb in enumerate(tree.query_ball_point(base[near], reach)):
        nb = np.asarray(nb, np.int64)
        w = np.exp(-0.5 * (np.linalg.norm(base[nb] - base[near[i]], axis=1) / sigma_mm) ** 2)
        out[i] = np.einsum("n,nkc->kc", w, full[nb]) / w.sum()
    top = np.linalg.norm(D, axis=2).max(axis=0)                 # (B-1,)
    now = np.linalg.norm(out, axis=2).max(axis=0)
    out *= np.where(now > 0, top / np.maximum(now, 1e-12), 0.0)[None, :, None]
    return near, out


# the wider copy is kept only when the fit gives it at least this share of the captured
# amplitude (on the captured side) and lowers the loss at all.  On 34 cheek lifts of eight
# synthetic subjects (docs/tuning_constants_adt.md, WIDE_SHARE) every copy a share of 0.5
# refused (0.00-0.45 x, 9) was 0.11-0.65 mm better kept and none was worse, while the generic
# lift itself (the widen test's scan, ten noise draws) gives it 0.000-0.026 x and must not keep
# it: 0.08 is the middle of the gap up to the smallest share that paid (0.13 x).  Lids and
# brows get no copy (add_wide: one-way tables only)
WIDE_SHARE = 0.08


def add_wide(prior, own, scale) -> None:
    """Set ``prior.wide``: a copy of the family (a MotionPrior, its captured table ``own``
    alone) with the wider copy of that table as a last member at 0, moving on the captured
    side only (up to twice the table's border: a wider motion, not another one).  Only for
    a table moving one way (a lift; borders from 0): on synth_0005 the fit never gave the
    lids' or brows' copies a share (under 0.15 x, or reversed), and an expression's lid
    parts got worse with theirs.  Nothing for an expression or viseme (``scale`` None)
    or a table without vertices."""

    if scale is None or len(own.vertices) == 0 or prior.parts is not None or own.borders[0] < 0:
        return
    vw, Dw = widened(own.borders, own.vertices, own.displacements, prior.base)
    a = float(prior.x0[0])
    side = (0.0, 2.0 * float(own.borders[-1])) if a >= 0 else (2.0 * float(own.borders[0]), 0.0)
    k = len(prior.tables)
    prior.wide = replace(prior, tables=prior.tables + [(own.borders, vw, Dw, scale)],
                         x0=np.r_[prior.x0, 0.0], names=prior.names + [prior.names[0] + "_wide"],
                         limits={**prior.limits, k: side}, wide=None)


def fit_wide(prior, *args, **kwargs):
    """:func:`adt_synthesis.prior_fit.fit_prior` of ``prior.wide`` (same arguments after
    the prior), kept when the wide member carries WIDE_SHARE of the captured amplitude and
    the loss drops at all: (x, info) with info["accepted"] saying so, or None without a
    wide family."""
    wide = prior.wide
    if wide is None:
        return None
    x, info = fit_prior(wide, *args, min_gain=0.0, **kwargs)
    share = float(info["x_fitted"][-1]) / float(wide.x0[0]) if wide.x0[0] != 0 else 0.0
    info["wide_share"] = share
    info["accepted"] = bool(info["accepted"] and share >= WIDE_SHARE)
    return x, info
