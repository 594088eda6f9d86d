"""Synthetic subjects with ground truth: the simulated range scanner (:mod:`.scanner`) and
the truth layout the evaluation reads (``TRUTH.md``)."""
