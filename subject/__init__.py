"""The subject folder's manifest (``subject.toml``, DESIGN.md "Subject directory"): read and
validated before any work starts, written by synth.

Public API: :func:`read_manifest`, :func:`write_manifest`, :func:`manifest_text` and the records
:class:`Subject`, :class:`Capture`, :class:`Photos`, :class:`Board`; ``UNIT_MM``.
"""

from subject.manifest import (UNIT_MM, UNITS, Board, Capture, Photos, Subject, manifest_text, read_manifest,
                              write_manifest)

__all__ = ["read_manifest", "write_manifest", "manifest_text", "Subject", "Capture", "Photos", "Board",
           "UNIT_MM", "UNITS"]
