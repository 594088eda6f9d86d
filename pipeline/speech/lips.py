"""The inner-lip opening of a posed Face, and which of a model's expressions open the lips.

The opening is measured at the inner-lip feature points, upper against lower: FDP 2.2/2.3
(middle), 2.6/2.8 and 2.7/2.9 (half way to the corners); it is the largest of the three
vertical gaps ``y(upper) - y(lower)`` in the Face's own frame (y up), in mm.  0 or less means
the lips meet (negative: pressed, the upper inner lip below the lower one's edge).  The
points are the generic head's, valid on every model fitted from it (they share the Face's
vertex order).
"""

from __future__ import annotations

import numpy as np

from headmodel.adt_eval import compile_adt, fap_values
from headmodel.faps import EXPRESSIONS
from headmodel.generic import generic_feature_points

__all__ = ["LIP_PAIRS", "inner_lip_vertices", "inner_lip_opening", "lip_opening_expressions"]

LIP_PAIRS = (("2.2", "2.3"), ("2.6", "2.8"), ("2.7", "2.9"))


def inner_lip_vertices(n_face_vertices: int) -> np.ndarray | None:
    """(3, 2) int64 Face vertex indices (upper, lower) of :data:`LIP_PAIRS`, or None when the
    Face is not the generic head's topology (the points would be meaningless)."""
    fp = generic_feature_points()
    pairs = [(fp.get(a), fp.get(b)) for a, b in LIP_PAIRS]
    if any(p is None or p.node != "Face" or p.vertex is None for pair in pairs for p in pair):
        return None
    idx = np.array([[a.vertex, b.vertex] for a, b in pairs], dtype=np.int64)
    return idx if idx.max() < n_face_vertices else None


def inner_lip_opening(face_points: np.ndarray, vertices: np.ndarray) -> float:
    """Largest vertical inner-lip gap in mm; face_points (V, 3) posed Face points, vertices
    (3, 2) from :func:`inner_lip_vertices`."""
    p = np.asarray(face_points, dtype=np.float64)
    return float(np.max(p[vertices[:, 0], 1] - p[vertices[:, 1], 1]))


def lip_opening_expressions(scene, adt, closure_visemes=("PP",), *, limit_mm: float = 1.0) -> tuple[str, ...]:
    """The expressions that, at full intensity (63) over a full closure viseme, leave the
    inner lips more than ``limit_mm`` open on this model: the ones the mouth-closure rule
    must hold back.  () when the model's Face has no inner-lip points."""
    face = scene.node("Face") if "Face" in scene.names() else None
    if face is None:
        return ()
    idx = inner_lip_vertices(len(face.points))
    if idx is None:
        return ()
    compiled = compile_adt(adt, scene)
    out = []
    for name in EXPRESSIONS[1:]:
        for vis in closure_visemes:
            pts = compiled.deform(fap_values({"viseme": (vis, 0, 63), "expression": (name, 63)}))
            if "Face" in pts and inner_lip_opening(pts["Face"], idx) > limit_mm:
                out.append(name)
                break
    return tuple(out)
