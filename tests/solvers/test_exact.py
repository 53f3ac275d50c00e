"""Exact solver: equals brute force, agrees across methods, never worse than the heuristics."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rex.errors import UnsupportedError
from rex.problems import TSPInstance, generate
from rex.problems.scaling import IntegerData
from rex.solvers import ExactSolver, IsolatedSolver, LkhSolver, OrToolsSolver
from rex.solvers.exact import brute_force_path, cp_sat_path, held_karp_path
from tests.conftest import completable_prefix
from tests.solvers.helpers import assert_valid_completion


def all_tours_optimum(inst, prefix) -> int:
    """Independent oracle: cost of every full tour that starts with prefix."""
    cost = IntegerData(inst).cost
    free = [j for j in range(1, inst.num_nodes) if j not in prefix]
    best = None
    for order in itertools.permutations(free):
        tour = (*prefix, *order, 0)
        value = int(sum(cost[a, b] for a, b in itertools.pairwise(tour)))
        best = value if best is None else min(best, value)
    return best


@pytest.mark.parametrize("customers", [2, 4, 6, 8])
def test_exact_equals_brute_force_on_small_instances(customers, rng):
    """Each exact method equals the optimum over all tours, with and without a prefix."""
    for method_options in ({}, {"brute_force_max": 0}, {"brute_force_max": 0, "dp_max": 0}):
        solver = ExactSolver(**method_options)
        for seed in range(4):
            inst = generate("tsp", customers, seed)
            for prefix in [(0,), completable_prefix(inst, rng, seed)]:
                sol = solver.solve(inst, prefix)
                assert sol.proven_optimal
                assert sol.scaled_objective == all_tours_optimum(inst, prefix)
                assert_valid_completion(inst, prefix, sol)


@pytest.mark.parametrize("free", [1, 5, 9, 11])
def test_three_methods_agree(free):
    """Held-Karp, CP-SAT and brute force find the same cost."""
    inst = generate("tsp", free + 2, free)
    cost = IntegerData(inst).cost
    nodes = np.arange(2, free + 3)
    values = {f(cost, 1, nodes).cost for f in (held_karp_path, cp_sat_path)}
    if free <= 8:
        values.add(brute_force_path(cost, 1, nodes).cost)
    assert len(values) == 1


def test_asymmetric_matrix_is_solved_exactly():
    """An asymmetric matrix is solved to the optimum over all tours."""
    rng = np.random.default_rng(3)
    matrix = rng.uniform(1, 10, size=(8, 8))
    np.fill_diagonal(matrix, 0)
    inst = TSPInstance(travel_time=matrix)
    for options in ({}, {"dp_max": 0, "brute_force_max": 0}):
        assert ExactSolver(**options).solve(inst, (0, 3)).scaled_objective == all_tours_optimum(
            inst, (0, 3)
        )


def test_optimal_value_includes_the_prefix():
    """optimal_value counts the prefix's length, so a fixed prefix never costs less."""
    inst = generate("tsp", 7, 1)
    solver = ExactSolver()
    assert solver.optimal_value(inst, (0, 4, 2)) == all_tours_optimum(inst, (0, 4, 2))
    assert solver.optimal_value(inst) <= solver.optimal_value(inst, (0, 4, 2))


def test_exact_is_never_worse_than_lkh_or_ortools_at_20(rng):
    """At 20 customers the exact solver is never worse than LKH or OR-Tools."""
    exact = ExactSolver()
    ortools = OrToolsSolver(time_limit=None, solution_limit=100)
    with IsolatedSolver(LkhSolver()) as lkh:
        for seed in range(6):
            inst = generate("tsp", 20, seed)
            prefix = completable_prefix(inst, rng, seed)
            best = exact.solve(inst, prefix).scaled_objective
            assert best <= lkh.solve(inst, prefix).scaled_objective
            assert best <= ortools.solve(inst, prefix).scaled_objective


def test_exact_serves_only_tsp():
    """The exact TSP solver refuses other problems by name."""
    with pytest.raises(UnsupportedError, match="does not serve 'tsptw'"):
        ExactSolver().solve(generate("tsptw", 5, 0))


def test_bad_exact_options_are_named():
    """An exact option out of range is refused naming its range."""
    with pytest.raises(UnsupportedError, match=r"dp_max must be in 0\.\.20"):
        ExactSolver(dp_max=30)
