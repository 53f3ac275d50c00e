"""Exact TSPTW equals brute force over every feasible order, and refuses large residuals."""

from __future__ import annotations

import itertools

import pytest

from rex.errors import SolveError, UnsupportedError
from rex.problems import TSPTWInstance
from rex.problems.scaling import IntegerData
from rex.solvers import ExactTSPTWSolver
from tests.solvers.helpers import assert_valid_completion


def brute_force(inst, prefix):
    data, best = IntegerData(inst), None
    free = [j for j in range(1, inst.num_nodes) if j not in prefix]
    for order in itertools.permutations(free):
        route = (*prefix, *order, 0)
        if inst.evaluate([route]).feasible:
            cost = data.route_cost(route)
            best = cost if best is None else min(best, cost)
    return best


def test_equals_brute_force_with_tight_windows():
    """The exact TSPTW solver equals brute force under tight windows, after prefixes."""
    solver, compared = ExactTSPTWSolver(), 0
    for seed in range(12):
        inst, tour = TSPTWInstance.generate(7, seed, max_window=3.0, with_tour=True)
        for cut in (1, 2, 4):
            prefix = tour[:cut]
            expected = brute_force(inst, prefix)
            sol = solver.solve(inst, prefix)
            assert sol.proven_optimal and sol.scaled_objective == expected
            assert_valid_completion(inst, prefix, sol)
            compared += 1
    assert compared == 36


def test_infeasible_windows_are_a_solve_error():
    """Windows no order can meet are a SolveError saying so."""
    square = [[0, 0], [0, 1], [1, 1], [1, 0]]
    # 1 and 3 both close at 1.2: whichever is second is late, though each is reachable alone
    inst = TSPTWInstance(coords=square, windows=[[0, 100], [0, 1.2], [0, 100], [0, 1.2]])
    with pytest.raises(SolveError, match="meets every window"):
        ExactTSPTWSolver().solve(inst)


def test_large_residual_is_refused():
    """More free customers than the exact solver takes are refused with the count."""
    inst = TSPTWInstance.generate(15, 0)
    with pytest.raises(UnsupportedError, match="at most 12 free customers, got 15"):
        ExactTSPTWSolver().solve(inst)
