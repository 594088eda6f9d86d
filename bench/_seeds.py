"""The ``--seeds`` argument every study takes: a range (``1-5``), a list (``1,3,4``) or one seed."""

from __future__ import annotations

__all__ = ["seed_list"]


def seed_list(text: str) -> list[int]:
    """Seeds named by ``text``: ``"1-5"`` -> [1, 2, 3, 4, 5], ``"1,3"`` -> [1, 3], ``"8"`` -> [8]."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        seeds.extend(range(int(lo), int(hi) + 1) if sep else [int(lo)])
    return seeds
