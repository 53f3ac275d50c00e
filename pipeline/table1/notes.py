"""A table row's notes: what each of its splits remarks, said once."""

from __future__ import annotations

import re


def merge_notes(notes: list[str]) -> str:
    """One row's notes from all its splits, each kind of remark said once.

    Every split of a classifier row repeats the same remarks with its own figures
    ("timed on 10000 warm routes; bf16 19.07 s / 10K"); a remark that differs from
    an earlier one only in its numbers is left out, so the first split's stays.
    """
    kept: dict[str, str] = {}
    for note in notes:
        for part in note.split("; "):
            kept.setdefault(re.sub(r"\d+(?:\.\d+)?", "#", part), part)
    return "; ".join(kept.values())
