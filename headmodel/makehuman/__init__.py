"""The MakeHuman face model (vendored CC0 assets, headmodel/data/makehuman): identity sliders and
expression units that deform the generic head, as the generic ADT's builder and the synthetic
subjects (synth) use them.

    assets       the assets: base mesh groups, targets, identity sliders, expression units
    generic      the generic head with its MakeHuman correspondence (load_generic)
    deform       world meshes of a scene, displacements carried onto them
    motions      unit, rotation and composite motions of feature-point references
    expressions  the FAP motion table as MakeHuman expression units (build_expressions)
    identity     a random person: identity sliders and their displacement field (make_identity)

Public API: :func:`load_generic`, :func:`make_identity`, :func:`build_expressions`.
"""

from headmodel.makehuman.expressions import ExpressionModel, build_expressions
from headmodel.makehuman.generic import Generic, load_generic
from headmodel.makehuman.identity import IdentitySettings, make_identity

__all__ = ["load_generic", "Generic", "make_identity", "IdentitySettings", "build_expressions",
           "ExpressionModel"]
