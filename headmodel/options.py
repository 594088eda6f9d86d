"""Options objects: frozen dataclasses of a function's tuning, with their documented defaults.

A function that takes many settings takes ``options`` (its dataclass, or None for the defaults)
and keyword changes of single fields, ``f(..., options=None, **changes)``: the dataclass is
the one place that names, types and documents them, and a misspelt name is a TypeError.
"""

from __future__ import annotations

from dataclasses import replace

__all__ = ["with_changes"]


def with_changes(cls, options, changes: dict):
    """``options`` (an instance of the frozen dataclass ``cls``, or None for ``cls()``) with the
    fields named in ``changes`` replaced; TypeError for a name that is not a field of ``cls``."""
    base = cls() if options is None else options
    if not isinstance(base, cls):
        raise TypeError(f"options must be a {cls.__name__}, got {type(base).__name__}")
    if not changes:
        return base
    unknown = sorted(set(changes) - set(cls.__dataclass_fields__))
    if unknown:
        raise TypeError(f"{cls.__name__} has no option {', '.join(map(repr, unknown))}")
    return replace(base, **changes)
