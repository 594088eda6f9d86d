"""The synthetic person the synth photo tests photograph: one identity and its painted grid."""

from __future__ import annotations

import numpy as np

from headmodel.makehuman.generic import load_generic
from headmodel.makehuman.identity import make_identity
from synth.grid import grid_edges

__all__ = ["painted_person"]


def painted_person(seed: int = 21):
    """(generic, truth scene, grid edges (G, 2) int64, nose tip (3,) mm world): the generic
    head made into the person of ``seed`` (headmodel.makehuman.identity) and the generic
    grid on its Face, seeded at the nose tip (feature point 9.3)."""
    g = load_generic()
    truth, _ = make_identity(np.random.default_rng(seed), g)
    face = truth.node(g.face)
    fp = g.feature_points.get("9.3")
    grid = grid_edges(face.face_sizes, face.face_index, seed_vertex=getattr(fp, "vertex", None))
    return g, truth, grid, truth.world_points(g.face)[fp.vertex]
