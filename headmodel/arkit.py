"""ARKit's 52 blend shapes as combinations of MPEG-4 FAPs (docs/arkit_mapping.md).

:data:`ARKIT_FAPS` gives, per ARKit name, the FAP amplitudes (FAP units) that blend shape
means at weight 1; a weight w means w times them, and shapes add (FAPs superpose).  "Left"
is the face's own left, as in ARKit (the subject's left eye) and MPEG-4 (``_l_``).  The
amplitudes are this project's choice, made to look like Apple's reference pictures on the
generic head at about the FAPs' usable ranges; since FAPs scale with each face's FAPU, one
table serves every model.  Shapes that turn the eyes or the jaw (eyeLook*, jawOpen,
jawLeft/Right/Forward) also drive Transforms: as morph targets they carry the skin's motion
only, and the node rotation follows from the same FAPs (:func:`arkit_fap_matrix`).
"""

from __future__ import annotations

import numpy as np

from headmodel.adt import ADT
from headmodel.adt_eval import compile_adt
from headmodel.blend_targets import ExtraTarget
from headmodel.fap_values import FAPValues
from headmodel.faps import N_FAPS, fap_by_number
from headmodel.scenegraph import Scene

__all__ = ["ARKIT_NAMES", "ARKIT_FAPS", "arkit_fap_matrix", "arkit_targets", "arkit_to_faps"]

_EYE_TURN = 40000       # AU (0.4 rad, 23 degrees): ARKit's eyeLook at 1 is about a full look aside
_EYE_PITCH = 30000

# name -> {FAP number: amplitude at weight 1}
ARKIT_FAPS: dict[str, dict[int, float]] = {
    "eyeBlinkLeft": {19: 1080, 21: 150},
    "eyeLookDownLeft": {25: _EYE_PITCH, 19: 250},
    "eyeLookInLeft": {23: -_EYE_TURN},          # the left eye turns toward the nose (face's right)
    "eyeLookOutLeft": {23: _EYE_TURN},
    "eyeLookUpLeft": {25: -_EYE_PITCH, 19: -250},
    "eyeSquintLeft": {21: 400, 41: 200},
    "eyeWideLeft": {19: -500},
    "eyeBlinkRight": {20: 1080, 22: 150},
    "eyeLookDownRight": {26: _EYE_PITCH, 20: 250},
    "eyeLookInRight": {24: _EYE_TURN},          # yaw_r_eyeball's positive motion is to the left
    "eyeLookOutRight": {24: -_EYE_TURN},
    "eyeLookUpRight": {26: -_EYE_PITCH, 20: -250},
    "eyeSquintRight": {22: 400, 42: 200},
    "eyeWideRight": {20: -500},
    "jawForward": {14: 400},
    "jawLeft": {15: -600},                      # shift_jaw's positive motion is to the right
    "jawRight": {15: 600},
    "jawOpen": {3: 1080},
    "mouthClose": {4: 300, 5: 600, 8: 300, 9: 300, 10: 600, 11: 600},
    "mouthFunnel": {16: 500, 17: 500, 6: -200, 7: -200, 4: -200, 5: -400},
    "mouthPucker": {16: 700, 17: 700, 6: -400, 7: -400},
    "mouthLeft": {6: 300, 7: -300},
    "mouthRight": {6: -300, 7: 300},
    "mouthSmileLeft": {12: 500, 6: 250, 41: 200},
    "mouthSmileRight": {13: 500, 7: 250, 42: 200},
    "mouthFrownLeft": {12: -400, 6: 100},
    "mouthFrownRight": {13: -400, 7: 100},
    "mouthDimpleLeft": {6: 250, 12: 100, 53: 150},
    "mouthDimpleRight": {7: 250, 13: 100, 54: 150},
    "mouthStretchLeft": {6: 400, 12: -150, 10: -300},
    "mouthStretchRight": {7: 400, 13: -150, 11: -300},
    "mouthRollLower": {16: -500, 5: 300, 10: 300, 11: 300},
    "mouthRollUpper": {17: -500, 4: 300, 8: 300, 9: 300},
    "mouthShrugLower": {16: 300, 5: 500, 18: 300},
    "mouthShrugUpper": {4: -300, 8: -300, 9: -300},
    "mouthPressLeft": {10: 300, 8: 150},
    "mouthPressRight": {11: 300, 9: 150},
    "mouthLowerDownLeft": {10: -700, 57: -500},
    "mouthLowerDownRight": {11: -700, 58: -500},
    "mouthUpperUpLeft": {8: -400, 55: -300},
    "mouthUpperUpRight": {9: -400, 56: -300},
    "browDownLeft": {31: -400, 33: -400, 35: -300, 37: 300},
    "browDownRight": {32: -400, 34: -400, 36: -300, 38: 300},
    "browInnerUp": {31: 500, 32: 500},
    "browOuterUpLeft": {35: 500, 33: 250},
    "browOuterUpRight": {36: 500, 34: 250},
    "cheekPuff": {39: 600, 40: 600},
    "cheekSquintLeft": {41: 600},
    "cheekSquintRight": {42: 600},
    "noseSneerLeft": {61: 300, 63: 150},
    "noseSneerRight": {62: 300, 63: 150},
    "tongueOut": {45: 1080, 3: 300},
}

ARKIT_NAMES: tuple[str, ...] = tuple(ARKIT_FAPS)
assert len(ARKIT_NAMES) == 52


def arkit_fap_matrix() -> np.ndarray:
    """(52, 68) float64: row k = the FAP amplitudes of ARKIT_NAMES[k] at weight 1 (column
    n-1 = FAP n), so FAPs = weights (N, 52) @ matrix."""
    m = np.zeros((len(ARKIT_NAMES), N_FAPS))
    for k, name in enumerate(ARKIT_NAMES):
        for fap, amp in ARKIT_FAPS[name].items():
            m[k, fap - 1] = amp
    return m


def arkit_to_faps(weights: np.ndarray) -> np.ndarray:
    """(N, 52) ARKit weights in ARKIT_NAMES order -> (N, 68) FAP amplitudes."""
    w = np.asarray(weights, dtype=np.float64).reshape(-1, len(ARKIT_NAMES))
    return w @ arkit_fap_matrix()


def arkit_targets(scene: Scene, adt: ADT) -> list[ExtraTarget]:
    """The 52 ARKit shapes as ExtraTargets: each the ADT's mesh motion (local points, mm) at
    its FAP combination, on every mesh the combination moves; ``record`` names the FAPs."""
    compiled = compile_adt(adt, scene, dtype=np.float64)
    neutral = compiled.deform(FAPValues())
    out = []
    for name, row in zip(ARKIT_NAMES, arkit_fap_matrix()):
        moved = compiled.deform(FAPValues(low=row))
        # every shape is on the Face (engines look all 52 names up there), even one that
        # only turns a node (eyeLookIn*: a zero target)
        disp = {mesh: moved[mesh] - neutral[mesh] for mesh in moved
                if mesh == "Face" or np.any(moved[mesh] != neutral[mesh])}
        faps = {fap_by_number(f).name: float(a) for f, a in ARKIT_FAPS[name].items()}
        out.append(ExtraTarget(name, disp, {"arkit": name, "faps": faps}))
    return out
