"""A generated block of a markdown file, kept between two marker lines and rewritten in place."""

from __future__ import annotations

from rex.errors import RexError


def replace_between(text: str, begin: str, end: str, body: str) -> str | None:
    """``text`` with ``body`` between the markers ``begin`` and ``end`` (the first ``end``
    after ``begin``), one blank line kept before what follows; None when it lacks them."""
    start = text.find(begin)
    stop = text.find(end, start) if start >= 0 else -1
    if stop < 0:
        return None
    rest = text[stop + len(end) :].lstrip("\n")
    return text[:start] + f"{begin}\n{body}{end}\n" + ("\n" + rest if rest else "")


def replace_block(text: str, begin: str, end: str, body: str, name: str = "README") -> str:
    """:func:`replace_between`, for a file that must have the markers (called ``name`` in the
    error).

    Raises
    ------
    RexError
        When ``text`` lacks either marker.
    """
    new = replace_between(text, begin, end, body)
    if new is None:
        raise RexError(f"{name}: expected the markers {begin!r} and {end!r}, in that order")
    return new
