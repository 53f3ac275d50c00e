"""Counterfactual routes: prefix + alternative edge, constraints held, minimal skips, never better."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rex.counterfactual import (
    QuestionError,
    WhyNotQuestion,
    alternatives,
    check_question,
    counterfactual,
    sample_question,
)
from rex.problems import TSPTWInstance, generate, join_routes
from rex.solvers import OrToolsSolver
from rex.solvers.exact_tsptw import ExactTSPTWSolver

ROUTE_SOLVER = OrToolsSolver(time_limit=None, solution_limit=60)


@pytest.mark.parametrize("problem", ["tsptw", "pctsp", "pctsptw", "cvrp"])
def test_counterfactual_takes_prefix_and_alternative_and_holds_constraints(problem):
    """A counterfactual keeps the prefix, takes the alternative next and stays feasible."""
    rng = np.random.default_rng(3)
    for seed in range(6):
        inst = generate(problem, 12, seed)
        sol = ROUTE_SOLVER.solve(inst)
        question = sample_question(rng, inst, sol)
        cf = counterfactual(inst, sol, question)
        route = sol.routes[question.vehicle]
        flat = join_routes(cf.routes)
        expected = (
            *join_routes(sol.routes[: question.vehicle]),
            *route[1 : question.step],
            question.alternative,
        )
        assert flat[: len(expected)] == expected
        assert cf.counterfactual_edge == (route[question.step - 1], question.alternative)
        for r in cf.routes:  # every constraint holds on the nodes it visits
            assert inst.walk(r)[1] is None
        if not cf.skipped:
            assert cf.evaluation.feasible
        else:
            assert set(cf.skipped) == set(cf.evaluation.unvisited)


def max_visitable(inst, prefix) -> int:
    """Exact: the most remaining customers any order can still reach in time."""
    free = [j for j in range(1, inst.num_nodes) if j not in prefix]
    for size in range(len(free), -1, -1):
        for subset in itertools.combinations(free, size):
            for order in itertools.permutations(subset):
                if inst.walk((*prefix, *order, 0))[1] is None:
                    return size
    return 0


def test_skips_only_what_no_order_can_reach():
    """Tight windows, N = 6: the best effort visits as many customers as possible (brute force)."""
    checked = 0
    for seed in range(12):
        inst, tour = TSPTWInstance.generate(6, seed, max_window=1.0, with_tour=True)
        for step in range(1, 6):
            for node in alternatives(inst, [tour], 0, step):
                cf = counterfactual(inst, [tour], WhyNotQuestion(0, step, node))
                prefix = cf.prefix
                assert inst.customers - len(cf.skipped) == len(set(prefix) - {0}) + max_visitable(
                    inst, prefix
                )
                checked += bool(cf.skipped)
    assert checked >= 5  # the test did meet detours that force skips


def test_counterfactual_of_an_optimal_route_is_never_better():
    """No counterfactual of an optimal route is better than it."""
    exact = ExactTSPTWSolver()
    for seed in range(10):
        inst = generate("tsptw", 7, seed)
        actual = exact.solve(inst)
        best = inst.evaluate(actual.routes).objective
        for step in range(1, 7):
            for node in alternatives(inst, actual.routes, 0, step):
                cf = counterfactual(inst, actual, WhyNotQuestion(0, step, node), solver=exact)
                if not cf.skipped:
                    assert cf.evaluation.objective >= best - 1e-9


def test_cvrp_earlier_vehicles_are_kept():
    """A CVRP counterfactual keeps the vehicles before the one asked about."""
    inst = generate("cvrp", 14, 2)
    sol = ROUTE_SOLVER.solve(inst)
    assert len(sol.routes) >= 2
    later = sol.routes[1]
    alternative = next(a for a in alternatives(inst, sol.routes, 1, 1) if a != 0)
    cf = counterfactual(inst, sol, WhyNotQuestion(1, 1, alternative))
    assert cf.routes[0] == sol.routes[0] and cf.routes[1][:2] == (0, alternative)
    assert later[1] != alternative


@pytest.mark.parametrize(
    ("question", "message"),
    [
        (WhyNotQuestion(1, 1, 3), "vehicle 1 does not exist"),
        (WhyNotQuestion(0, 0, 3), "step 0 does not exist"),
        (WhyNotQuestion(0, 99, 3), "step 99 does not exist"),
        (WhyNotQuestion(0, 2, 40), "node 40 does not exist"),
        (WhyNotQuestion(0, 2, 0), "the depot is no alternative"),
    ],
)
def test_bad_questions_say_which_rule_they_break(question, message):
    """A question naming a vehicle, step or node that does not exist says which."""
    inst = generate("tsptw", 8, 1)
    sol = ROUTE_SOLVER.solve(inst)
    with pytest.raises(QuestionError, match=message):
        counterfactual(inst, sol, question)


def test_visited_late_and_overfull_alternatives_are_refused():
    """Alternatives visited before, already next, too late or too heavy are refused with why."""
    inst, route = TSPTWInstance.generate(10, 1, max_window=1.0, with_tour=True)
    with pytest.raises(QuestionError, match="already visited before step 3"):
        counterfactual(inst, [route], WhyNotQuestion(0, 3, route[1]))
    with pytest.raises(QuestionError, match="is the actual next node"):
        counterfactual(inst, [route], WhyNotQuestion(0, 3, route[3]))
    # a customer the PCTSPTW route skips, whose window has closed by the last step
    pc = generate("pctsptw", 20, 2)
    pc_route = ROUTE_SOLVER.solve(pc).route
    step = len(pc_route) - 1
    late = [
        j
        for j in range(1, 21)
        if j not in pc_route and j not in alternatives(pc, [pc_route], 0, step)
    ]
    assert late
    with pytest.raises(QuestionError, match="cannot be reached in time"):
        counterfactual(pc, [pc_route], WhyNotQuestion(0, step, late[0]))
    names = [f"stop-{chr(65 + v)}" for v in range(pc.num_nodes)]
    with pytest.raises(QuestionError) as refused:  # with names and a clock: the user's words
        check_question(pc, [pc_route], WhyNotQuestion(0, step, late[0]), names, "t={:.1f}".format)
    assert refused.value.args[0].startswith(f"{names[late[0]]} cannot be reached in time after ")
    assert f"closes at t={pc.windows[late[0], 1]:.1f}" in str(refused.value)
    assert "node " not in str(refused.value)
    cvrp = generate("cvrp", 12, 0)
    sol = ROUTE_SOLVER.solve(cvrp)
    route, first = sol.routes[0], sol.routes[1]
    big = max(first[1:-1], key=lambda j: cvrp.demands[j])
    step = len(route) - 1  # the return: the vehicle is nearly full
    remaining = cvrp.capacity - cvrp.demands[list(route)].sum()
    if cvrp.demands[big] > remaining:
        with pytest.raises(QuestionError, match="does not fit the remaining capacity"):
            counterfactual(cvrp, sol, WhyNotQuestion(0, step, big))


def test_sample_question_is_uniform_over_steps_with_alternatives():
    """Sampled questions cover every step that has an alternative, about evenly."""
    inst = generate("tsptw", 10, 4)
    sol = ROUTE_SOLVER.solve(inst)
    rng = np.random.default_rng(0)
    steps = [sample_question(rng, inst, sol).step for _ in range(600)]
    eligible = [t for t in range(1, len(sol.route)) if alternatives(inst, sol.routes, 0, t)]
    counts = np.bincount(steps, minlength=len(sol.route))[eligible]
    assert set(steps) == set(eligible) and 1 in eligible  # the first edge is asked about too
    assert counts.min() > 600 / len(eligible) * 0.5
