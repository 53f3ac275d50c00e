"""A classifier reads coordinates of any scale as the unit square it was trained on, and says so."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from rex.explain import explain, kyoto_tour, parse_question, template_text
from rex.model import classify, examples_from_routes, load_classifier
from rex.problems import TSPTWInstance
from rex.solvers import make_solver


@pytest.fixture(scope="module")
def shipped():
    return load_classifier("tsptw20/ec_ce")


def test_the_shipped_classifier_labels_routes_at_another_scale_as_in_the_unit_square(shipped):
    """TSPTW-20 routes with coordinates and windows x1000 (as a VRPLIB file has them) get the
    labels their unit-square originals get; read raw, most routes got one class only."""
    solver = make_solver("pyvrp", iterations=100)
    same = total = 0
    for seed in range(20):
        instance = TSPTWInstance.generate(customers=20, seed=seed)
        routes = solver.solve(instance).routes
        big = TSPTWInstance(coords=instance.coords * 1000, windows=instance.windows * 1000)
        labels = [
            np.asarray(classify(shipped, [examples_from_routes(i, routes)])[0].labels[0])
            for i in (instance, big)
        ]
        same += int((labels[0] == labels[1]).sum())
        total += labels[0].size
    assert same / total >= 0.97


@pytest.fixture(scope="module")
def kyoto_question():
    tour = kyoto_tour()
    route = make_solver("pyvrp", iterations=200).solve(tour.instance).routes
    text = "Why Ginkaku-ji after Fushimi Inari instead of Kiyomizu-dera?"
    return tour, route, parse_question(text, route[0], tour.names)


def test_an_explanation_says_when_its_classifier_read_rescaled_coordinates(shipped, kyoto_question):
    """The Kyoto tour is in longitude and latitude: the note gives its span, in the text too."""
    tour, route, question = kyoto_question
    explained = explain(tour.instance, route, question, names=tour.names, classifier=shipped)
    assert explained.scale_note is not None
    assert "span 0.07994 by 0.07168" in explained.scale_note
    assert explained.scale_note in template_text(explained)


def test_no_note_without_a_classifier_or_inside_the_unit_square(shipped, kyoto_question):
    """An annotator reads no features; a generated instance is read unchanged."""
    tour, route, question = kyoto_question
    assert explain(tour.instance, route, question, names=tour.names).scale_note is None
    instance = TSPTWInstance.generate(customers=8, seed=3)
    routes = make_solver("pyvrp", iterations=50).solve(instance).routes
    from rex.counterfactual import WhyNotQuestion

    generated = explain(instance, routes, WhyNotQuestion(0, 1, routes[0][2]), classifier=shipped)
    assert generated.scale_note is None


def test_the_note_names_penalties_and_prizes_read_in_the_training_frame():
    """A PCTSP instance x100 with prizes x40: both notes; the generated original: none."""
    from rex.explain.explanation import scale_note
    from rex.problems import generate
    from rex.problems.coords_scale import in_other_frame

    instance = generate("pctsp", 10, 3)
    assert scale_note(instance) is None
    note = scale_note(in_other_frame(instance, 100.0, prize_factor=40.0))
    assert "and its penalties by the same factor" in note
    assert f"asks for {40.0 * instance.min_prize:.6g}, so it read every prize relative" in note
    assert "penalties" not in scale_note(in_other_frame(generate("tsptw", 10, 3), 100.0))
