"""PyVRP adapter: TSPTW, CVRP and the prize problems, prefixes as residuals, deterministic."""

from __future__ import annotations

import dataclasses
import itertools

import pytest

from rex.errors import RouteError, UnsupportedError
from rex.problems import (
    CVRPInstance,
    PCTSPInstance,
    PCTSPTWInstance,
    TSPInstance,
    TSPTWInstance,
    generate,
)
from rex.problems.scaling import IntegerData
from rex.solvers import ExactSolver, PyVrpSolver, make_solver
from rex.solvers.exact_tsptw import ExactTSPTWSolver
from tests.conftest import completable_prefix
from tests.solvers.helpers import assert_valid_completion


@pytest.mark.parametrize("problem", ["tsptw", "cvrp", "pctsp", "pctsptw"])
def test_random_prefixes_are_completed_feasibly(problem, rng):
    """PyVRP completes random prefixes of every problem it serves feasibly."""
    solver = PyVrpSolver(iterations=200)
    for seed in range(4):
        inst = generate(problem, 12, seed)
        for prefix in [
            (0,),
            completable_prefix(inst, rng, seed),
            completable_prefix(inst, rng, seed),
        ]:
            assert_valid_completion(inst, prefix, solver.solve(inst, prefix))


def test_tsptw_reaches_the_proven_optimum_after_any_prefix(rng):
    """N = 9: PyVRP's residual answers equal the exact TSPTW's optimal values."""
    solver, exact = PyVrpSolver(iterations=300), ExactTSPTWSolver()
    for seed in range(6):
        inst = TSPTWInstance.generate(customers=9, seed=seed)
        for prefix in [(0,), completable_prefix(inst, rng, seed)]:
            assert (
                solver.solve(inst, prefix).scaled_objective
                == exact.solve(inst, prefix).scaled_objective
            )


def test_a_search_started_from_the_optimum_keeps_it_in_one_iteration(rng):
    """TSPTW-12: hinted with the exact optimal route, one iteration returns an optimum."""
    solver, exact = PyVrpSolver(iterations=300, hinted_iterations=1), ExactTSPTWSolver()
    for seed in range(4):
        inst = TSPTWInstance.generate(customers=12, seed=seed)
        prefix = completable_prefix(inst, rng, seed)
        best = exact.solve(inst, prefix)
        hinted = solver.solve(inst, prefix, hint=best.route)
        assert hinted.scaled_objective == best.scaled_objective
        assert hinted.route[: len(prefix)] == prefix


def test_any_hint_gives_a_complete_feasible_answer(rng):
    """A hint that misses customers, repeats some or names prefix nodes is only a start."""
    solver = PyVrpSolver(iterations=50, hinted_iterations=5)
    for seed in range(4):
        inst, tour = TSPTWInstance.generate(customers=10, seed=seed, with_tour=True)
        prefix = completable_prefix(inst, rng, seed)
        for hint in [tour, tour[::-1], (0, 3, 3, 1, 0), (), tuple(range(11))]:
            assert_valid_completion(inst, prefix, solver.solve(inst, prefix, hint=hint))


def test_cvrp_open_vehicle_still_drives_home_and_matches_locks():
    """Residual CVRP: the open vehicle pays its way back; the value equals OR-Tools' locks at N = 7."""
    pyvrp = PyVrpSolver(iterations=300)
    locks = make_solver("ortools", time_limit=None, solution_limit=300, prefix_mode="locks")
    for seed in range(8):
        inst = CVRPInstance.generate(customers=7, seed=seed)
        flat = pyvrp.solve(inst).flat
        for cut in (2, 3, len(flat) - 2):
            prefix = flat[:cut]
            if prefix[-1] == 0 and cut == len(flat) - 2:
                continue
            ours = pyvrp.solve(inst, prefix)
            assert_valid_completion(inst, prefix, ours)
            assert ours.scaled_objective == locks.solve(inst, prefix).scaled_objective


def test_same_seed_and_iterations_give_the_same_routes():
    """The same seed and iterations give the same routes."""
    inst = CVRPInstance.generate(customers=20, seed=5)
    a = PyVrpSolver(iterations=150, seed=3).solve(inst)
    b = PyVrpSolver(iterations=150, seed=3).solve(inst)
    assert a.routes == b.routes


def test_restarts_return_the_best_of_their_seeds():
    """``restarts=k`` is the cheapest of the searches from seeds seed .. seed + k - 1."""
    inst = PCTSPInstance.generate(customers=30, seed=11)
    singles = [
        PyVrpSolver(iterations=5, seed=seed).solve(inst).scaled_objective for seed in range(7, 11)
    ]
    assert len(set(singles)) > 1  # the seeds do disagree at 5 iterations
    best = PyVrpSolver(iterations=5, seed=7, restarts=4).solve(inst)
    assert best.scaled_objective == min(singles)
    first = PyVrpSolver(iterations=5, seed=7, restarts=1).solve(inst)
    assert first.routes == PyVrpSolver(iterations=5, seed=7).solve(inst).routes


def test_patience_ends_a_search_that_stopped_improving():
    """``patience=k`` stops where the best went k iterations unchanged: the answer of a
    shorter search on the same trajectory, and no change when it cannot fire first."""
    inst = CVRPInstance.generate(customers=30, seed=4)
    full = PyVrpSolver(iterations=300, seed=1).solve(inst)
    patient = PyVrpSolver(iterations=300, seed=1, patience=2).solve(inst)
    shorter = [PyVrpSolver(iterations=k, seed=1).solve(inst) for k in range(1, 80)]
    assert patient.routes in [s.routes for s in shorter]
    assert patient.scaled_objective > full.scaled_objective  # it did stop early here
    never = PyVrpSolver(iterations=300, seed=1, patience=301).solve(inst)
    assert never.routes == full.routes


def prize_brute_force(inst, prefix) -> int:
    """Best integer objective over every feasible subset order that starts with ``prefix``."""
    data, rest = IntegerData(inst), [j for j in range(1, inst.num_nodes) if j not in prefix]
    best = None
    for k in range(len(rest) + 1):
        for chosen in itertools.permutations(rest, k):
            route = (*prefix, *chosen, 0)
            if inst.evaluate([route]).feasible:
                value = data.objective([route])
                best = value if best is None else min(best, value)
    return best


@pytest.mark.parametrize("cls", [PCTSPInstance, PCTSPTWInstance])
@pytest.mark.parametrize("penalty_factor", [1.0, 0.05])
def test_prize_problems_reach_the_brute_force_optimum(cls, penalty_factor, rng):
    """N = 6, after any prefix: the skip-vehicle model's value is the optimum.

    Penalties x0.05 make skipping cheap, so the minimum prize is what binds.
    """
    solver = PyVrpSolver(iterations=200)
    bound = 0
    for seed in range(5):
        base = cls.generate(customers=6, seed=seed)
        inst = dataclasses.replace(base, penalties=base.penalties * penalty_factor)
        for prefix in [(0,), completable_prefix(inst, rng, seed)]:
            ours = solver.solve(inst, prefix)
            assert_valid_completion(inst, prefix, ours)
            assert ours.scaled_objective == prize_brute_force(inst, prefix)
            prize = inst.evaluate(ours.routes).extras["prize"]
            bound += prize < inst.min_prize + 0.1
    if penalty_factor < 1:
        assert bound >= 3  # the test did exercise the minimum-prize constraint


def test_skipping_everything_still_pays_the_way_home():
    """Penalties of zero: the route goes home from the prefix's end, and pays for it."""
    base = PCTSPInstance.generate(customers=8, seed=3)
    inst = dataclasses.replace(base, penalties=base.penalties * 0, min_prize=0.0)
    solution = PyVrpSolver(iterations=100).solve(inst, (0, 4))
    assert solution.route == (0, 4, 0)
    assert solution.scaled_objective == IntegerData(inst).objective([(0, 4, 0)])


def test_tsp_is_refused_with_the_problems_it_serves():
    """A plain TSP is refused, listing the problems PyVRP serves."""
    with pytest.raises(UnsupportedError, match="serves"):
        PyVrpSolver().solve(generate("tsp", 5, 0))


@pytest.mark.parametrize(
    ("option", "message"),
    [
        ({"iterations": 0}, "iterations"),
        ({"seed": -1}, "seed"),
        ({"vehicles": 0}, "vehicles"),
        ({"hinted_iterations": 0}, "hinted_iterations"),
        ({"restarts": 0}, "restarts"),
        ({"restarts": None}, "restarts"),
        ({"patience": 0}, "patience"),
    ],
)
def test_bad_options_name_the_option(option, message):
    """PyVRP options out of range are refused by name."""
    with pytest.raises(UnsupportedError, match=message):
        PyVrpSolver(**option)


def test_unknown_option_is_named_by_make_solver():
    """make_solver names an option the solver does not have."""
    with pytest.raises(UnsupportedError, match="foo"):
        make_solver("pyvrp", foo=1)


def test_bad_prefix_is_refused_before_solving():
    """A prefix that visits a node twice is refused before solving."""
    with pytest.raises(RouteError):
        PyVrpSolver().solve(TSPTWInstance.generate(customers=6, seed=0), (0, 3, 3))


def test_tsp_compared_value_is_a_lower_bound_of_tsptw():
    """Sanity: the TSPTW route is never shorter than the unconstrained optimum."""
    inst = TSPTWInstance.generate(customers=8, seed=2)
    tsp = ExactSolver().optimal_value(TSPInstance(coords=inst.coords))
    assert PyVrpSolver().solve(inst).scaled_objective >= tsp
