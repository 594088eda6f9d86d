"""The generic head's own ADT: every parameter (66 low-level FAPs, 14 visemes, 6 expressions)
synthesized by adt_synthesis.synthesizer from deformed exports of the generic head, plus the
TEMPORAL blocks.  ``tools/build_generic_adt.py`` (``make generic-adt``) runs it.

    context      the generic head as the builders see it (Ctx, load_context)
    motions      motion specs: linear, rotation and sums, per parameter
    mouth, eyes, face, composites   the specs by region; visemes and expressions as recipes
    build        specs -> captures -> the ADT (build_adt)
    checks       every feature point moves as its FAP says (check_adt)
    transfer_check  how well MakeHuman's motions transfer onto the generic head

Public API: :func:`load_context`, :func:`build_adt`, :func:`check_adt`.
"""

from adt_synthesis.generic_adt.build import build_adt
from adt_synthesis.generic_adt.checks import check_adt
from adt_synthesis.generic_adt.context import Ctx, load_context

__all__ = ["load_context", "Ctx", "build_adt", "check_adt"]
