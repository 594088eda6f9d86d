"""Text formatting of whole arrays at once, shared by the text writers (VRML, OBJ, OFF, PLY).

One ``%`` operation over the flattened array formats 100k rows in about a tenth of a
second; ``repr`` (the default) is the shortest text that parses back to the same float.
"""

from __future__ import annotations

import numpy as np

__all__ = ["float_format", "rows", "rows_with_ints"]


def float_format(digits: int | None) -> str:
    """``%r`` (exact) for None, else ``%.<digits>g``."""
    return "%r" if digits is None else f"%.{int(digits)}g"


def rows(a: np.ndarray, lead: str = "", trail: str = "\n", fmt: str = "%r", what: str = "array") -> str:
    """(n, k) numbers -> n lines ``<lead>a b c<trail>``; NaN/inf refused (no text format stores them).

    Integer arrays are written with ``%d`` whatever ``fmt`` says.
    """
    a = np.asarray(a)
    if a.ndim != 2:
        raise ValueError(f"{what} must be 2-D, got shape {a.shape}")
    n, k = a.shape
    if n == 0:
        return ""
    if a.dtype.kind in "iu":
        fmt = "%d"
    elif not np.isfinite(a).all():
        raise ValueError(f"{what} holds NaN or infinite values; they cannot be written")
    line = lead + " ".join([fmt] * k) + trail
    text = (line * n) % tuple(a.ravel().tolist())
    if fmt == "%r":  # repr writes integral floats as "1.0"; nothing else ends in ".0"
        for end in (" ", ",", "\n"):
            text = text.replace(".0" + end, end)
    return text


def rows_with_ints(floats: np.ndarray, ints: np.ndarray, trail: str = "\n", fmt: str = "%r",
                   what: str = "array") -> str:
    """(n, k) floats and (n, m) ints -> n lines ``f1 .. fk i1 .. im<trail>`` (e.g. xyz + rgb)."""
    floats, ints = np.asarray(floats, dtype=np.float64), np.asarray(ints, dtype=np.int64)
    if not np.isfinite(floats).all():
        raise ValueError(f"{what} holds NaN or infinite values; they cannot be written")
    n, k = floats.shape
    if n == 0:
        return ""
    vals = np.empty((n, k + ints.shape[1]), dtype=object)
    vals[:, :k], vals[:, k:] = floats.tolist(), ints.tolist()
    line = " ".join([fmt] * k + ["%d"] * ints.shape[1]) + trail
    text = (line * n) % tuple(vals.ravel().tolist())
    if fmt == "%r":
        for end in (" ", "\n"):
            text = text.replace(".0" + end, end)
    return text
