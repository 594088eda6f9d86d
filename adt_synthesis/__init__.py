"""adt_synthesis: expression captures -> registered to the fitted neutral -> ADTs (+ temporal
parameters); and the generic head's own ADT.

    personalize      a subject's ADT: read its captures, register each, synthesize, merge the
                     generic tables for what was not captured (personalized_adt)
    registration     a capture (same-topology export or scan) onto the neutral (register_scan,
                     register_export); _scan_steps, capture_pose, color_slide, capture_rest
                     (_blend_weights), texture_flow, skin_marks (painted dots): its stages
    prior_fit, prior_family, prior_patterns, prior_components, prior_widen
                     the generic ADT as a prior: which tables a capture may move and their fit
    synthesizer      captures of one parameter -> its table (synthesize_adt)
    intervals, border_placement   interval borders and piecewise-linear displacements
    rigid_parts      Transform tables of rigid parts (eyes, jaw)
    generic_adt/     the generic head's own ADT

adt_synthesis imports headmodel and fitting (a capture scan is registered by the neutral fit's
code), nothing above.
"""

__all__ = ["personalize", "registration", "prior_fit", "prior_family", "prior_patterns", "prior_components",
           "prior_widen", "synthesizer", "intervals", "border_placement", "rigid_parts", "color_slide",
           "capture_rest", "capture_pose", "texture_flow", "skin_marks", "generic_adt"]
