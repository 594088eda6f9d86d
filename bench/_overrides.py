"""``--set MODULE.ATTR=VALUE`` for the studies: a module constant replaced for one run, so a
counterfactual (a gate opened or shut) is measured with the same command as the baseline."""

from __future__ import annotations

import ast
import importlib

__all__ = ["literal", "parse_set", "applied"]


def literal(text: str):
    """A value as a Python literal (``3`` an int, ``0.03`` a float, ``((6,3,1.5),)`` a tuple),
    else the text itself."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_set(text: str) -> tuple:
    """(module, attribute name, value) of ``MODULE.ATTR=VALUE``; the module imported."""
    name, _, value = text.partition("=")
    mod, _, attr = name.rpartition(".")
    module = importlib.import_module(mod)
    if not hasattr(module, attr):
        raise SystemExit(f"--set {text}: {mod} has no {attr}")
    return module, attr, literal(value)


class applied:
    """Context: the ``sets`` [(module, attr, value)] in place, the old values back on exit."""

    def __init__(self, sets):
        self.sets = list(sets)
        self.old = []

    def __enter__(self):
        self.old = [(m, a, getattr(m, a)) for m, a, _ in self.sets]
        for m, a, v in self.sets:
            setattr(m, a, v)
        return self

    def __exit__(self, *exc):
        for m, a, v in self.old:
            setattr(m, a, v)
        return False
