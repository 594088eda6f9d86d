"""The generic head's ADT: every parameter's captures through adt_synthesis.synthesizer.

:func:`build_adt` makes the captures of :func:`all_specs` (low-level FAPs 3..68, then the
14 visemes and 6 expressions), synthesizes them with :data:`SETTINGS`, rounds the
displacements to 4 decimals (FAPU units: <= 0.002 mm at any range end) and adds the
TEMPORAL blocks.
"""

from __future__ import annotations

import numpy as np

from adt_synthesis.synthesizer import SynthesisSettings, synthesize_adt
from headmodel.adt import ADT, MeshTable, TemporalBlock

from .composites import composite_specs, temporal_parameters
from .context import Ctx
from .eyes import eye_specs
from .face import face_specs
from .motions import Spec
from .mouth import mouth_specs

__all__ = ["SETTINGS", "DECIMALS", "low_level_specs", "all_specs", "build_adt"]

# the Tongue and the Hair are never Transform tables: their only named ancestors are the
# head Transforms, so a rigid tongue motion would otherwise move the whole head
SETTINGS = SynthesisSettings(threshold_mm=0.02, max_intervals=3, rigid_tol_mm=0.02,
                             rigid_nodes=("LeftEye", "RightEye", "LowerTeeth", "Face"))
DECIMALS = 4


def low_level_specs(ctx: Ctx) -> list[Spec]:
    """Specs of FAPs 3..68 in FAP order."""
    specs = sorted(mouth_specs(ctx) + eye_specs(ctx) + face_specs(ctx), key=lambda s: s.fap)
    got = [s.fap for s in specs]
    if got != list(range(3, 69)):
        raise AssertionError(f"low-level specs cover {got}")
    return specs


def all_specs(ctx: Ctx) -> list[Spec]:
    low = low_level_specs(ctx)
    return low + composite_specs({s.name: s.motion for s in low})


def _rounded(m: MeshTable) -> MeshTable | None:
    D = np.round(m.displacements, DECIMALS)
    keep = np.abs(D).reshape(len(D), -1).max(axis=1) > 0
    if not keep.any():
        return None
    return MeshTable(m.node, m.borders, m.vertices[keep], D[keep])


def build_adt(ctx: Ctx, specs: list[Spec] | None = None, progress=None) -> ADT:
    """The generic head's ADT (tables in spec order, temporal blocks last)."""
    specs = all_specs(ctx) if specs is None else specs
    tables = []
    for s in specs:
        if progress:
            progress(s)
        t = synthesize_adt(ctx.scene, s.captures(ctx), ctx.fapu, SETTINGS).tables
        if len(t) != 1:
            raise AssertionError(f"{s.fap} {s.name}: synthesized {len(t)} tables")
        t[0].meshes = [r for r in map(_rounded, t[0].meshes) if r is not None]
        tables.append(t[0])
    blocks = [TemporalBlock(k, n, f) for k, n, f in temporal_parameters().to_blocks()]
    return ADT(fapu=dict(ctx.fapu), tables=tables, temporal=blocks)
