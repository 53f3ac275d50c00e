"""Why-not questions from text: "Why Ginkaku-ji after Fushimi-Inari instead of Kiyomizu-dera?"

Names are matched to nodes robustly: case, accents, punctuation and spacing
are ignored, a name may be given by some of its words ("Fushimi-Inari
Shrine" for "Fushimi Inari-taisha Shrine"), and small misspellings are
accepted when they point at one node only. An unknown or ambiguous name is
a :class:`QuestionError` that lists the candidates.
"""

from __future__ import annotations

import difflib
import re
import unicodedata
from collections.abc import Sequence

from rex.counterfactual import QuestionError, WhyNotQuestion

# "why (do we) (visit|go to) X after Y, (instead of|and not|rather than|not) Z"
_AFTER = re.compile(
    r"why\b(?:\s+do\s+(?:we|you|i)|\s+does\s+it)?(?:\s+(?:visit|go\s+to|goes\s+to|go))?\s+"
    r"(?P<actual>.+?)\s+(?:after|from)\s+(?P<previous>.+?)\s*,?\s+"
    r"(?:instead\s+of|and\s+not|rather\s+than|not)\s+(?:to\s+)?(?P<alternative>.+?)\s*[?.!]*$",
    re.IGNORECASE,
)
# "why not Z after Y (instead of X)?"
_WHY_NOT = re.compile(
    r"why\s+not\s+(?:visit\s+|go\s+to\s+)?(?P<alternative>.+?)\s+(?:after|from)\s+"
    r"(?P<previous>.+?)(?:\s*,?\s+(?:instead\s+of|rather\s+than)\s+(?P<actual>.+?))?\s*[?.!]*$",
    re.IGNORECASE,
)
# "why not X first?", "why not start with X?": the route's first edge, from the start
_WHY_NOT_FIRST = re.compile(
    r"why\s+not\s+(?:(?:visit|go\s+to|see)\s+(?P<a>.+?)\s+first|start\s+(?:with|at)\s+(?P<b>.+?)"
    r"|(?P<c>.+?)\s+first)\s*[?.!]*$",
    re.IGNORECASE,
)


def normalise(text: str) -> str:
    """Lower case, accents stripped, every non-alphanumeric run as one space."""
    plain = unicodedata.normalize("NFKD", text)
    plain = "".join(ch for ch in plain if not unicodedata.combining(ch)).casefold()
    return " ".join(re.findall(r"[a-z0-9]+", plain))


def match_name(text: str, names: Sequence[str]) -> int:
    """The node whose name ``text`` means; ``QuestionError`` listing candidates otherwise."""
    query = normalise(text)
    keys = [normalise(n) for n in names]
    joined = query.replace(" ", "")
    exact = [i for i, k in enumerate(keys) if k == query or k.replace(" ", "") == joined]
    if len(exact) == 1:
        return exact[0]
    words = set(query.split())
    containing = [i for i, k in enumerate(keys) if words and words <= set(k.split())]
    if len(containing) == 1:
        return containing[0]
    if len(containing) > 1:
        raise QuestionError(
            f"{text!r} is ambiguous: it could be {', '.join(names[i] for i in containing)}"
        )
    squashed = [k.replace(" ", "") for k in keys]
    inside = [i for i, k in enumerate(squashed) if len(joined) >= 4 and joined in k]
    if len(inside) == 1:
        return inside[0]
    if len(inside) > 1:
        raise QuestionError(
            f"{text!r} is ambiguous: it could be {', '.join(names[i] for i in inside)}"
        )
    # misspellings: compare words, then whole names (and their beginnings) without spaces
    scores = []
    for i, k in enumerate(keys):
        word_score = sum(
            max(difflib.SequenceMatcher(None, w, kw).ratio() for kw in k.split()) for w in words
        ) / max(1, len(words))
        whole = max(
            difflib.SequenceMatcher(None, joined, squashed[i]).ratio(),
            difflib.SequenceMatcher(None, joined, squashed[i][: len(joined)]).ratio(),
        )
        scores.append((max(word_score, whole), i))
    scores.sort(reverse=True)
    best, second = scores[0], scores[1] if len(scores) > 1 else (0.0, -1)
    if best[0] >= 0.8 and best[0] - second[0] >= 0.05:
        return best[1]
    close = [names[i] for s, i in scores[:3] if s >= 0.5]
    hint = f"; closest: {', '.join(close)}" if close else f"; known: {', '.join(names)}"
    raise QuestionError(f"no destination called {text!r}{hint}")


def parse_question(
    text: str, route: Sequence[int], names: Sequence[str], vehicle: int = 0
) -> WhyNotQuestion:
    """Turn a why-not question about ``route`` into a :class:`WhyNotQuestion`.

    Accepted forms: "Why X after Y instead of Z?", "Why do we visit X after
    Y, and not Z?", "Why not Z after Y?", "Why not Z first?" / "Why not start
    with Z?" (the first edge; X, Y, Z are names of ``names``).
    """
    found = _AFTER.match(text.strip()) or _WHY_NOT.match(text.strip())
    first = None if found else _WHY_NOT_FIRST.match(text.strip())
    if first is not None:
        alternative = match_name(first["a"] or first["b"] or first["c"], names)
        return WhyNotQuestion(vehicle, 1, alternative)
    if found is None:
        raise QuestionError(
            f"cannot read the question {text!r}; ask e.g. 'Why {names[1]} after {names[0]} "
            f"instead of {names[-1]}?'"
        )
    previous = match_name(found["previous"], names)
    alternative = match_name(found["alternative"], names)
    route = [int(v) for v in route]
    steps = [t for t in range(1, len(route)) if route[t - 1] == previous]
    if not steps:
        raise QuestionError(f"the route never leaves {names[previous]}")
    step = steps[0]
    if found.groupdict().get("actual"):
        actual = match_name(found["actual"], names)
        if route[step] != actual:
            raise QuestionError(
                f"the route goes from {names[previous]} to {names[route[step]]}, "
                f"not to {names[actual]}"
            )
    return WhyNotQuestion(vehicle, step, alternative)
