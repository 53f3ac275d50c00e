"""An explanation says when its classifier reads routes larger than it was trained on."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from rex.counterfactual import WhyNotQuestion  # noqa: E402
from rex.explain.explanation import explain  # noqa: E402
from rex.explain.text import template_text  # noqa: E402
from rex.model import ClassifierConfig, EdgeClassifier, load_classifier, save_classifier  # noqa: E402
from rex.problems import generate  # noqa: E402
from rex.solvers import make_solver  # noqa: E402


@pytest.fixture(scope="module")
def route():
    instance = generate("tsptw", 8, 3)
    return instance, make_solver("pyvrp", iterations=50).solve(instance).routes


def _classifier(tmp_path, trained_customers):
    path = tmp_path / f"c{trained_customers}.pt"
    model = EdgeClassifier(ClassifierConfig(problem="tsptw", hidden=16, heads=2))
    save_classifier(model, path, trained_customers=trained_customers)
    return load_classifier(path)


def _explained(route, classifier):
    instance, routes = route
    question = WhyNotQuestion(0, 1, routes[0][2])
    return explain(instance, routes, question, solver=make_solver("pyvrp", iterations=50),
                   classifier=classifier)  # fmt: skip


def test_a_classifier_trained_on_smaller_routes_is_said_so(route, tmp_path):
    """Trained at N = 5, reading N = 8: the note names both sizes, in the text too."""
    explained = _explained(route, _classifier(tmp_path, 5))
    assert explained.size_note is not None
    assert "trained on routes of 5 customers; this instance has 8" in explained.size_note
    assert explained.size_note in template_text(explained)


def test_a_classifier_at_its_own_size_or_of_unknown_size_says_nothing(route, tmp_path):
    """Same size, or a file that does not record its size: no note."""
    assert _explained(route, _classifier(tmp_path, 8)).size_note is None
    assert _explained(route, _classifier(tmp_path, None)).size_note is None
