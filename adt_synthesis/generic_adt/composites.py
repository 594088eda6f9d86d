"""Visemes (FAP 1) and expressions (FAP 2) as sums of the low-level motions, and the
generic head's temporal parameters.

A recipe maps low-level FAP names to their amplitude (FAP units) at full intensity 63.
The motions are summed at each captured intensity, so arcs (the jaw, the lids) stay arcs:
- visemes: linear in the intensity, captured at 63 and, where the jaw or a lid moves (a
  nonlinear motion), also at 32;
- expressions: an accelerating profile, amplitude * (i / 63) ** 1.5, captured at 21, 42, 63.
"""

from __future__ import annotations

from headmodel.faps import EXPRESSIONS, VISEMES

from .motions import Rotation, Spec, Sum
from headmodel.temporal import ExpressionTiming, TemporalParameters

__all__ = ["VISEME_RECIPES", "EXPRESSION_RECIPES", "EXPRESSION_POWER", "composite_specs", "temporal_parameters"]

EXPRESSION_POWER = 1.5


def _both(stem_l: str, stem_r: str, a: float) -> dict:
    return {stem_l: a, stem_r: a}


_SPREAD = lambda a: _both("stretch_l_cornerlip", "stretch_r_cornerlip", a)        # noqa: E731
_SPREAD_O = lambda a: _both("stretch_l_cornerlip_o", "stretch_r_cornerlip_o", a)  # noqa: E731
_CORNERS = lambda a: _both("raise_l_cornerlip", "raise_r_cornerlip", a)           # noqa: E731
_LIDS_T = lambda a: _both("close_t_l_eyelid", "close_t_r_eyelid", a)              # noqa: E731
_LIDS_B = lambda a: _both("close_b_l_eyelid", "close_b_r_eyelid", a)              # noqa: E731
_BROW_I = lambda a: _both("raise_l_i_eyebrow", "raise_r_i_eyebrow", a)            # noqa: E731
_BROW_M = lambda a: _both("raise_l_m_eyebrow", "raise_r_m_eyebrow", a)            # noqa: E731
_BROW_O = lambda a: _both("raise_l_o_eyebrow", "raise_r_o_eyebrow", a)            # noqa: E731
_SQUEEZE = lambda a: _both("squeeze_l_eyebrow", "squeeze_r_eyebrow", a)           # noqa: E731
_CHEEKS = lambda a: _both("lift_l_cheek", "lift_r_cheek", a)                      # noqa: E731
_PUSH = lambda a: {"push_t_lip": a, "push_b_lip": a}                              # noqa: E731

VISEME_RECIPES = {
    # p b m: lips closed and pressed (the lower lip rises against the upper)
    "PP": {"open_jaw": 60, "raise_b_midlip": 190, "lower_t_midlip": 40, "raise_b_lip_lm": 170,
           "raise_b_lip_rm": 170, "raise_b_midlip_o": 120, **_PUSH(-60), **_SPREAD(-25)},
    # f v: the lower lip tucked up and back under the upper teeth, the upper lip lifted
    "FF": {"open_jaw": 90, "raise_b_midlip": 150, "push_b_lip": -330, "lower_t_midlip": -120,
           "lower_t_midlip_o": -80, **_SPREAD(30)},
    # th: tongue tip forward between the teeth
    "TH": {"open_jaw": 170, "thrust_tongue_tip": 160, "raise_tongue_tip": 40, "lower_t_midlip": -70},
    # t d: tongue tip up at the alveolar ridge, mouth slightly open
    "DD": {"open_jaw": 150, "raise_tongue_tip": 300, "lower_t_midlip": -50, **_SPREAD(30)},
    # k g: back of the tongue raised
    "kk": {"open_jaw": 220, "raise_tongue": 300, "lower_t_midlip": -40, **_SPREAD(30)},
    # ch j sh: lips pushed out and slightly funnelled, teeth near
    "CH": {"open_jaw": 110, **_PUSH(300), **_SPREAD(-90), "lower_t_midlip": -130, "raise_b_midlip": -120},
    # s z: teeth nearly closed, lips spread and parted
    "SS": {"open_jaw": 50, **_SPREAD(80), "lower_t_midlip": -80, "raise_b_midlip": -90},
    # n l: tongue tip up, mouth a little open
    "nn": {"open_jaw": 170, "raise_tongue_tip": 260, "lower_t_midlip": -40},
    # r: lips slightly rounded
    "RR": {"open_jaw": 130, **_PUSH(180), **_SPREAD(-110), "raise_tongue": 120, "lower_t_midlip": -40},
    # a: jaw open wide, the upper lip lifted a little
    "aa": {"open_jaw": 700, "lower_t_midlip": -90, **_SPREAD(40)},
    # e: mid opening, lips spread
    "E": {"open_jaw": 380, **_SPREAD(130), "lower_t_midlip": -70, **_CORNERS(40)},
    # i: small opening, lips spread wide
    "ih": {"open_jaw": 220, **_SPREAD(170), **_CORNERS(60), "lower_t_midlip": -50},
    # o: rounded, open
    "oh": {"open_jaw": 520, **_SPREAD(-130), **_PUSH(160), **_SPREAD_O(-40)},
    # u: rounded, protruded, small opening
    "ou": {"open_jaw": 200, **_SPREAD(-170), **_SPREAD_O(-50), **_PUSH(380), "lower_t_midlip": -60,
           "raise_b_midlip": -60},
}

EXPRESSION_RECIPES = {
    # eyebrows relaxed; mouth open, corners pulled back and up, cheeks lifted (a squint)
    "joy": {**_CORNERS(260), **_SPREAD(110), **_CHEEKS(110), **_LIDS_T(160), **_LIDS_B(160),
            "open_jaw": 160, "lower_t_midlip": -70},
    # inner eyebrows bent upward; eyes slightly closed; mouth corners down, chin up
    "sadness": {**_BROW_I(130), **_SQUEEZE(40), **_BROW_O(-40), **_LIDS_T(260), **_CORNERS(-170),
                "depress_chin": 120, "raise_b_midlip": 60},
    # inner brows down and together; eyes wide; lips pressed, nostrils flared
    "anger": {**_BROW_I(-130), **_BROW_M(-70), **_SQUEEZE(90), **_LIDS_T(-100), **_LIDS_B(120),
              "raise_b_midlip": 110, "lower_t_midlip": 60, **_SPREAD(-40), **_PUSH(-60),
              "stretch_l_nose": 60, "stretch_r_nose": 60},
    # brows raised and together, inner brows up; eyes wide and tense; mouth open, lips stretched
    "fear": {**_BROW_I(210), **_BROW_M(140), **_BROW_O(70), **_SQUEEZE(80), **_LIDS_T(-150),
             **_LIDS_B(60), "open_jaw": 170, **_SPREAD(140), "lower_t_midlip": -50},
    # upper lip raised and curled, asymmetric; nose wrinkled up; lower lids up
    "disgust": {"lower_t_midlip": -160, "lower_t_lip_lm": -230, "lower_t_lip_rm": -120, "raise_nose": 80,
                "stretch_l_nose": 70, "stretch_r_nose": 40, "push_b_lip": 120, **_CORNERS(-70),
                **_LIDS_B(150), **_BROW_I(-60)},
    # brows raised; upper lids wide open, lower relaxed; jaw open
    "surprise": {**_BROW_I(160), **_BROW_M(170), **_BROW_O(150), **_LIDS_T(-170), "open_jaw": 460,
                 "lower_t_midlip": -40},
}


def _nonlinear(motions: dict, recipe: dict) -> bool:
    return any(isinstance(motions[n], Rotation) and motions[n].rate is None or n == "open_jaw"
               for n in recipe)


def composite_specs(motions: dict) -> list[Spec]:
    """Specs of the 14 visemes and 6 expressions; motions {FAP name: low-level motion}."""
    out = []
    for name in VISEMES[1:]:
        recipe = VISEME_RECIPES[name]
        amps = [32, 63] if _nonlinear(motions, recipe) else [63]
        out.append(Spec(1, name, Sum([(motions[n], a, 1.0) for n, a in recipe.items()]), amps))
    for name in EXPRESSIONS[1:]:
        recipe = EXPRESSION_RECIPES[name]
        out.append(Spec(2, name, Sum([(motions[n], a, EXPRESSION_POWER) for n, a in recipe.items()]),
                        [21, 42, 63]))
    return out


# onset s, onset shape, climax level, tremor, offset s, offset shape: surprise is sudden and
# brief, fear and anger fast, sadness slow to come and slower to go, joy and disgust between
EXPRESSION_TIMING = {
    "joy": (0.45, "ease_in_out", 1.0, 0.03, 0.9, "ease_out"),
    "sadness": (1.1, "ease_in_out", 0.95, 0.02, 1.6, "ease_out"),
    "anger": (0.3, "ease_in", 1.0, 0.04, 0.8, "ease_out"),
    "fear": (0.25, "ease_out", 1.0, 0.05, 1.0, "ease_in_out"),
    "disgust": (0.5, "ease_in_out", 0.9, 0.02, 0.8, "ease_out"),
    "surprise": (0.15, "ease_out", 1.0, 0.0, 1.2, "ease_in_out"),
}


def temporal_parameters():
    """headmodel.temporal.TemporalParameters of the generic head (blink, head, mouth
    closure: the defaults; per-expression timings: :data:`EXPRESSION_TIMING`)."""

    return TemporalParameters(expressions={k: ExpressionTiming(*v) for k, v in EXPRESSION_TIMING.items()})
