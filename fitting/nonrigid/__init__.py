"""Optimal-step non-rigid ICP (Amberg et al. 2007) with embedded deformation, as the scan fit and
the capture registration use it.

    nricp       the schedule of stiffness stages and the result (NricpResult)
    stages      one stage: the affine system, the correspondences, the solves
    primitives  the sparse rows, factorisations and correspondences every stage shares
    refine      the last per-vertex stage along the normals
    reverse     the scan's own claims on its closest vertices

Public API: :func:`nricp`, :func:`normal_refine`, :func:`control_graph`.
"""

from fitting.nonrigid.nricp import DEFAULT_SCHEDULE, ControlGraph, NricpOptions, NricpResult, control_graph, nricp
from fitting.nonrigid.refine import normal_refine

__all__ = ["nricp", "NricpOptions", "NricpResult", "DEFAULT_SCHEDULE", "control_graph", "ControlGraph", "normal_refine"]
