"""Why-not questions in words: robust name matching, ambiguity and unknown names listed."""

from __future__ import annotations

import pytest

from rex.counterfactual import QuestionError
from rex.explain.kyoto import kyoto_tour
from rex.explain.questions import match_name, parse_question

NAMES = kyoto_tour().names
ROUTE = (0, 3, 2, 6, 5, 7, 1, 4, 8, 0)


@pytest.mark.parametrize(
    ("text", "node"),
    [
        ("Ginkaku-ji Temple", 2),
        ("ginkakuji", 2),
        ("Ginkaku-jí", 2),  # accent
        ("Fushimi-Inari Shrine", 3),  # some of the words, other punctuation
        ("Ryoan-ji", 7),
        ("Kiyomzu-dera", 4),  # a misspelling
        ("geishinkan", 6),
    ],
)
def test_names_match_robustly(text, node):
    """Destination names match despite case, accents, punctuation, partial words and typos."""
    assert match_name(text, NAMES) == node


def test_an_ambiguous_name_lists_the_candidates():
    """An ambiguous name lists the destinations it could be."""
    with pytest.raises(QuestionError, match=r"ambiguous.*Kinkaku-ji Temple.*Ginkaku-ji Temple"):
        match_name("Temple", NAMES)


def test_an_unknown_name_lists_the_closest():
    """An unknown name lists the closest destinations."""
    with pytest.raises(QuestionError, match="no destination called 'Tokyo Tower'; closest"):
        match_name("Tokyo Tower", NAMES)


@pytest.mark.parametrize(
    "text",
    [
        "Why do we visit Ginkaku-ji Temple after Fushimi-Inari Shrine, instead of Kiyomizu-dera?",
        "Why Ginkaku-ji after Fushimi Inari and not Kiyomizu-dera?",
        "why not Kiyomizudera after Fushimi Inari?",
    ],
)
def test_question_forms_give_step_and_alternative(text):
    """Each way of asking gives the same step and alternative."""
    question = parse_question(text, ROUTE, NAMES)
    assert (question.step, question.alternative) == (2, 4)


def test_a_question_about_an_edge_the_route_does_not_take_is_refused():
    """A question about an edge the route does not take says where the route goes."""
    with pytest.raises(QuestionError, match="goes from Fushimi Inari-taisha Shrine to Ginkaku-ji"):
        parse_question("Why Nijo-jo after Fushimi Inari instead of Kiyomizu-dera?", ROUTE, NAMES)


def test_an_unreadable_question_shows_an_example():
    """A question that cannot be read is answered with an example of one that can."""
    with pytest.raises(QuestionError, match=r"ask e\.g\. 'Why"):
        parse_question("Is this a good route?", ROUTE, NAMES)


@pytest.mark.parametrize(
    "text",
    [
        "why not go to Kinkaku-ji first?",
        "Why not Kinkakuji first",
        "why not start with Kinkaku-ji?",
    ],
)
def test_why_not_x_first_asks_about_the_first_edge(text):
    """ "Why not X first?": the edge out of the start, X the alternative."""
    question = parse_question(text, ROUTE, NAMES)
    assert (question.step, question.alternative) == (1, 1)
