"""Exact PCTSP with a prefix equals brute force over every subset and order, by both methods."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rex.errors import SolveError, UnsupportedError
from rex.problems import PCTSPInstance
from rex.problems.scaling import IntegerData
from rex.solvers import CAPABILITIES, ExactPCTSPSolver, make_solver
from rex.solvers.exact_pctsp import cp_sat_prize_path, held_karp_prize_path
from tests.solvers.helpers import assert_valid_completion

SQUARE = [[0, 0], [0, 1], [1, 1], [1, 0], [0.5, 0.05]]


def brute_force(inst, prefix):
    """The best objective over every subset of the free customers, in every order."""
    data, best = IntegerData(inst), None
    free = [j for j in range(1, inst.num_nodes) if j not in prefix]
    need = data.prize_still_needed(prefix)
    for size in range(len(free) + 1):
        for subset in itertools.combinations(free, size):
            if data.prizes[list(subset)].sum() < need:
                continue
            for order in itertools.permutations(subset):
                value = data.objective([(*prefix, *order, 0)])
                best = value if best is None else min(best, value)
    return best


@pytest.mark.parametrize("dp_max", [12, 0])  # Held-Karp, then CP-SAT for every size
def test_equals_brute_force_over_subsets_and_orders(dp_max):
    """Both methods find the brute-force optimum, prefix kept, minimum prize met."""
    solver, compared = ExactPCTSPSolver(dp_max=dp_max), 0
    for seed in range(10):
        inst = PCTSPInstance.generate(7, seed)
        for prefix in ((0,), (0, 3), (0, 5, 2)):
            sol = solver.solve(inst, prefix)
            assert sol.proven_optimal and sol.scaled_objective == brute_force(inst, prefix)
            assert_valid_completion(inst, prefix, sol)
            compared += 1
    assert compared == 30


def test_the_minimum_prize_forces_an_expensive_visit():
    """Corner 2 is far and cheap to skip, but without its prize the target is missed."""
    prizes, penalties = [0, 0.2, 0.5, 0.2, 0.1], [0, 0.01, 0.01, 0.01, 0.01]
    for dp_max in (12, 0):
        solver = ExactPCTSPSolver(dp_max=dp_max)
        free = PCTSPInstance(coords=SQUARE, prizes=prizes, penalties=penalties, min_prize=0.0)
        assert solver.solve(free).route == (0, 0)  # nothing to collect: stay home
        bound = PCTSPInstance(coords=SQUARE, prizes=prizes, penalties=penalties, min_prize=0.45)
        assert 2 in solver.solve(bound).route


def test_a_prefix_that_cannot_reach_the_target_is_refused():
    """After customer 1, the others' prizes no longer reach what is still needed."""
    inst = PCTSPInstance(
        coords=SQUARE, prizes=[0, 0.1, 0.1, 0.1, 0.1], penalties=[0, 1, 1, 1, 1], min_prize=0.4
    )
    for dp_max in (12, 0):
        solution = ExactPCTSPSolver(dp_max=dp_max).solve(inst, (0, 1, 2, 3))
        assert solution.route == (0, 1, 2, 3, 4, 0)  # the last prize is needed
    # from customer 1 through {2, 3} only: 0.2 on offer, 0.3 still needed
    data = IntegerData(inst)
    need = data.prize_still_needed((0, 1))
    for method in (held_karp_prize_path, cp_sat_prize_path):
        with pytest.raises(SolveError, match=rf"prize still needed \({need}\)"):
            method(data.cost, 1, np.array([2, 3]), data.prizes, data.penalties, need)


def test_options_are_checked_and_the_solver_is_registered():
    """A bad threshold names its value; ``make_solver`` and the capability table know it."""
    with pytest.raises(UnsupportedError, match=r"dp_max must be in 0\.\.18.*got 19"):
        ExactPCTSPSolver(dp_max=19)
    with pytest.raises(UnsupportedError, match=r"time_limit must be positive.*got 0"):
        ExactPCTSPSolver(time_limit=0)
    assert isinstance(make_solver("exact_pctsp", dp_max=4), ExactPCTSPSolver)
    assert CAPABILITIES["exact_pctsp"] == frozenset({"pctsp"})
