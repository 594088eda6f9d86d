"""Commands on a single model: ``show``, ``demo``."""

from __future__ import annotations

from pipeline.cli import app  # noqa: F401  (commands are added here by the renderer work)
