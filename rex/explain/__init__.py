"""Explanations of one route at a time: why this edge, and not that one?

>>> from rex.explain import explain, template_text, kyoto_tour
>>> from rex.counterfactual import WhyNotQuestion

:func:`explain` builds the counterfactual route of a why-not question, labels
both routes' edges with their intentions and compares what each choice leads
to; :func:`template_text` (or :func:`llm_text`) writes it up;
:func:`draw_explanation` draws both routes.
"""

from rex.explain.explanation import Explanation, default_solver, explain
from rex.explain.kyoto import Tour, clock_seconds, kyoto_tour
from rex.explain.llm import LLMConfig, WrittenText, llm_question, llm_text
from rex.explain.pictures import draw_explanation
from rex.explain.questions import match_name, parse_question
from rex.explain.text import Units, template_text
from rex.explain.values import Comparison, EdgeIntention, RouteValues

__all__ = [
    "Comparison",
    "EdgeIntention",
    "Explanation",
    "LLMConfig",
    "RouteValues",
    "Tour",
    "Units",
    "WrittenText",
    "clock_seconds",
    "default_solver",
    "draw_explanation",
    "explain",
    "kyoto_tour",
    "llm_question",
    "llm_text",
    "match_name",
    "parse_question",
    "template_text",
]
