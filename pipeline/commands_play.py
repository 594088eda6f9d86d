"""Commands that play FAPs on a model: ``pose``, ``animate``, ``sheet``."""

from __future__ import annotations

from pipeline.cli import app  # noqa: F401  (commands are added here by the ADT engine work)
