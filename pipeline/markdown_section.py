"""A generated block of a markdown file, kept between two marker lines and rewritten in place."""

from __future__ import annotations


def replace_between(text: str, begin: str, end: str, body: str) -> str | None:
    """``text`` with ``body`` between the markers ``begin`` and ``end`` (the first ``end``
    after ``begin``), one blank line kept before what follows; None when it lacks them."""
    start = text.find(begin)
    stop = text.find(end, start) if start >= 0 else -1
    if stop < 0:
        return None
    rest = text[stop + len(end) :].lstrip("\n")
    return text[:start] + f"{begin}\n{body}{end}\n" + ("\n" + rest if rest else "")
