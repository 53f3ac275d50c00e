"""Assertions every solver test shares."""

from __future__ import annotations

from rex.problems.base import RoutingInstance, join_routes
from rex.problems.scaling import IntegerData
from rex.solvers import Solution


def assert_valid_completion(instance: RoutingInstance, prefix, solution: Solution) -> None:
    """Feasible, prefix honoured, integer objective matches an independent recount."""
    evaluation = instance.evaluate(solution.routes)
    assert evaluation.feasible, evaluation.violation
    assert join_routes(solution.routes)[: len(prefix)] == tuple(prefix)
    if instance.visits_all:
        assert not evaluation.unvisited
    assert solution.scaled_objective == IntegerData(instance).objective(solution.routes)
    assert abs(solution.scaled_objective / 1e6 - evaluation.objective) < 1e-6 * instance.num_nodes
