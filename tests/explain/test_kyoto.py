"""The Kyoto tour: the paper's route and question, answered from the data."""

from __future__ import annotations

import pytest

from rex.counterfactual import QuestionError, WhyNotQuestion
from rex.explain.explanation import explain
from rex.explain.kyoto import kyoto_tour
from rex.explain.text import Units, template_text
from rex.solvers import OrToolsSolver

SOLVER = OrToolsSolver(time_limit=None, solution_limit=200)


@pytest.fixture(scope="module")
def tour():
    return kyoto_tour()


@pytest.fixture(scope="module")
def answer(tour):
    actual = SOLVER.solve(tour.instance)
    question = WhyNotQuestion(0, 2, tour.names.index("Kiyomizu-dera Temple"))
    return explain(tour.instance, actual, question, solver=SOLVER, names=tour.names)


def test_the_tour_instance_follows_the_data(tour):
    """Nine nodes, windows relative to 07:00, stays as service time, asymmetric matrix."""
    i = tour.instance
    assert i.num_nodes == 9 and tour.names[0] == "Kyoto Station"
    geishinkan = tour.names.index("Kyoto Geishinkan")
    assert tuple(i.windows[geishinkan]) == (3.5 * 3600, 4.5 * 3600)
    assert i.service_time[geishinkan] == 2.5 * 3600
    assert tour.clock(i.windows[geishinkan][1]) == "11:30"
    assert not i.symmetric


def test_actual_route_is_the_reference_itinerary(tour, answer):
    """Station, Fushimi, Ginkaku-ji, Geishinkan, ... 7,934 s of travel, back 20:12 (facts §9.8)."""
    names = [tour.names[v] for v in answer.actual_routes[0]]
    assert names[:4] == [
        "Kyoto Station",
        "Fushimi Inari-taisha Shrine",
        "Ginkaku-ji Temple",
        "Kyoto Geishinkan",
    ]
    assert answer.actual.long_term_length == 7934
    assert tour.clock(answer.actual.return_time) == "20:12"


def test_counterfactual_misses_the_geishinkan_tour(tour, answer):
    """Kiyomizu-dera first: the English-guided tour at Kyoto Geishinkan is out of reach."""
    geishinkan = tour.names.index("Kyoto Geishinkan")
    assert answer.comparison.newly_missed_if_cf == (geishinkan,)
    assert answer.cf.long_term_length == 6931
    assert answer.comparison.extra_length_if_cf == 6931 - 7934
    assert answer.cf.feasibility_ratio == pytest.approx(6 / 7)
    text = template_text(answer, Units(tour.clock, tour.remarks))
    # names, window and remark come from the data files, not from this test
    assert "can no longer reach Kyoto Geishinkan within its window 10:30-11:30" in text
    assert "English guided tour" in text


def test_an_impossible_alternative_is_a_clear_error(tour, answer):
    """Going back to Fushimi (already visited) at step 3 is not a question one can ask."""
    fushimi = tour.names.index("Fushimi Inari-taisha Shrine")
    with pytest.raises(QuestionError):
        explain(tour.instance, answer.actual_routes, WhyNotQuestion(0, 3, fushimi), solver=SOLVER)
