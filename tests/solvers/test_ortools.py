"""OR-Tools adapter: every problem, both prefix modes, never a silently dropped node."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rex.errors import RouteError, SolveError, UnsupportedError
from rex.problems import TSPTWInstance, generate
from rex.solvers import ExactSolver, OrToolsSolver
from tests.conftest import PROBLEM_NAMES, completable_prefix
from tests.solvers.helpers import assert_valid_completion

FAST = {"time_limit": None, "solution_limit": 30}


@pytest.mark.parametrize("mode", ["locks", "residual"])
@pytest.mark.parametrize("problem", PROBLEM_NAMES)
def test_random_prefixes_are_completed_feasibly(problem, mode, rng):
    """OR-Tools completes random prefixes of every problem feasibly, in both prefix modes."""
    solver = OrToolsSolver(prefix_mode=mode, **FAST)
    for seed in range(4):
        inst = generate(problem, 12, seed)
        for prefix in [
            (0,),
            completable_prefix(inst, rng, seed),
            completable_prefix(inst, rng, seed),
        ]:
            assert_valid_completion(inst, prefix, solver.solve(inst, prefix))


@pytest.mark.parametrize("mode", ["locks", "residual"])
def test_both_prefix_modes_reach_the_exact_optimum_on_small_tsp(mode, rng):
    """At N = 8, GLS finds the optimum; locks and residual agree with the exact solver."""
    solver, exact = (
        OrToolsSolver(prefix_mode=mode, time_limit=None, solution_limit=300),
        ExactSolver(),
    )
    for seed in range(5):
        inst = generate("tsp", 8, seed)
        prefix = completable_prefix(inst, rng, seed)
        assert (
            solver.solve(inst, prefix).scaled_objective
            == exact.solve(inst, prefix).scaled_objective
        )


def test_cvrp_closed_vehicles_in_prefix_stay_as_given():
    """Vehicles the prefix closed stay as given; the open one goes on from its last node."""
    inst = generate("cvrp", 15, 2)
    for mode in ("locks", "residual"):
        sol = OrToolsSolver(prefix_mode=mode, **FAST).solve(inst, (0, 3, 4, 0, 5))
        assert sol.routes[0] == (0, 3, 4, 0) and sol.routes[1][:2] == (0, 5)
        assert_valid_completion(inst, (0, 3, 4, 0, 5), sol)


def test_complete_prefix_is_returned_unchanged():
    """A prefix that is already a whole tour comes back as it is."""
    inst, tour = TSPTWInstance.generate(10, 1, with_tour=True)
    assert OrToolsSolver(**FAST).solve(inst, tour).route == tour


def test_tight_windows_never_drop_a_node():
    """Cappart windows are tight: every answer visits all nodes or the call fails with a reason."""
    solver = OrToolsSolver(time_limit=None, solution_limit=50)
    solved = 0
    for seed in range(8):
        inst = TSPTWInstance.generate(20, seed, distribution="cappart")
        try:
            sol = solver.solve(inst)
        except SolveError as exc:
            assert "no feasible completion" in str(exc)
            continue
        solved += 1
        assert sorted(sol.route[1:-1]) == list(range(1, 21))
    assert solved >= 4


def test_unreachable_customer_fails_before_solving():
    """A prefix after which a customer's window can no longer be met fails before the search."""
    inst, tour = TSPTWInstance.generate(20, 5, with_tour=True)
    # jump straight to the customer the random tour visits last: earlier windows close meanwhile
    late_first = (0, tour[-2])
    with pytest.raises(SolveError, match="can no longer be reached before its window closes"):
        OrToolsSolver(**FAST).solve(inst, late_first)


def test_pc_min_prize_holds_after_a_prefix(rng):
    """Completions of PCTSPTW prefixes still collect min_prize."""
    solver = OrToolsSolver(prefix_mode="residual", **FAST)
    for seed in range(4):
        inst = generate("pctsptw", 20, seed)
        prefix = completable_prefix(inst, rng, seed)
        ev = inst.evaluate(solver.solve(inst, prefix).routes)
        assert ev.extras["prize"] >= inst.min_prize - 1e-9


def test_solution_limit_makes_runs_deterministic():
    """With a solution limit, two runs give the same routes."""
    inst = generate("cvrp", 20, 1)
    first = OrToolsSolver(**FAST).solve(inst, (0, 7))
    assert OrToolsSolver(**FAST).solve(inst, (0, 7)).routes == first.routes


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"first_solution_strategy": "FASTEST"}, "unknown first_solution_strategy 'FASTEST'"),
        ({"metaheuristic": "ANNEALING"}, "unknown metaheuristic 'ANNEALING'"),
        ({"prefix_mode": "pins"}, "unknown prefix_mode 'pins'"),
        ({"time_limit": -1}, "time_limit must be positive"),
        ({"solution_limit": 0}, "solution_limit must be a positive integer"),
        ({"time_limit": None}, "never stops on its own"),
        ({"vehicles": 0}, "vehicles must be a positive integer"),
    ],
)
def test_bad_options_are_named(options, message):
    """Bad solver options are refused naming the option and what was expected."""
    with pytest.raises(UnsupportedError, match=message):
        OrToolsSolver(**options)


def test_bad_prefix_is_rejected_before_solving():
    """A prefix that visits a node twice is refused before solving."""
    inst = generate("tsp", 5, 0)
    with pytest.raises(RouteError, match="visits node 2 twice"):
        OrToolsSolver(**FAST).solve(inst, (0, 2, 2))


def test_too_few_vehicles_for_the_prefix_is_named():
    """A prefix with more vehicle routes than the solver has vehicles is refused by number."""
    inst = generate("cvrp", 10, 0)
    with pytest.raises(UnsupportedError, match="fewer than the 2 vehicle routes"):
        OrToolsSolver(vehicles=1, **FAST).solve(inst, (0, 1, 0, 2))


def test_matrix_instance_with_service_times():
    """Service time is added on departure; the solution respects it."""
    rng = np.random.default_rng(0)
    matrix = rng.integers(300, 1800, size=(7, 7)).astype(float)
    np.fill_diagonal(matrix, 0)
    windows = [[0, 50000]] + [[0, 40000]] * 6
    inst = TSPTWInstance(travel_time=matrix, windows=windows, service_time=[0] + [3600] * 6)
    sol = OrToolsSolver(**FAST).solve(inst, (0, 3))
    assert_valid_completion(inst, (0, 3), sol)
    assert inst.evaluate(sol.routes).states[0].arrival[-1] >= 6 * 3600


@settings(max_examples=25, deadline=None)
@given(
    order=st.permutations(list(range(1, 11))),
    cut=st.integers(0, 10),
    mode=st.sampled_from(["locks", "residual"]),
)
def test_any_cvrp_prefix_that_fits_is_completed(order, cut, mode):
    """Property: a random capacity-respecting CVRP prefix is honoured exactly."""
    inst = generate("cvrp", 10, 4)
    prefix, load = [0], 0
    for node in order[:cut]:
        if load + inst.demands[node] > inst.capacity:
            prefix.append(0)
            load = 0
        prefix.append(node)
        load += int(inst.demands[node])
    sol = OrToolsSolver(prefix_mode=mode, **FAST).solve(inst, tuple(prefix))
    assert_valid_completion(inst, tuple(prefix), sol)


@settings(max_examples=25, deadline=None)
@given(order=st.permutations(list(range(1, 10))), cut=st.integers(0, 9))
def test_any_tsp_prefix_gives_the_exact_value_in_both_modes(order, cut):
    """Property: on 9 customers, locks, residual and exact agree on every prefix."""
    inst = generate("tsp", 9, 11)
    prefix = (0, *order[:cut])
    best = ExactSolver().solve(inst, prefix).scaled_objective
    for mode in ("locks", "residual"):
        solver = OrToolsSolver(prefix_mode=mode, time_limit=None, solution_limit=400)
        assert solver.solve(inst, prefix).scaled_objective == best


def test_residual_cvrp_open_vehicle_pays_its_way_home():
    """Regression (seed 1238): residual mode let the open vehicle end at once for free."""
    inst = generate("cvrp", 20, 1238)
    solution = OrToolsSolver(prefix_mode="residual", time_limit=None, solution_limit=200).solve(
        inst, (0, 1)
    )
    assert solution.routes[0] != (0, 1, 0)
    assert_valid_completion(inst, (0, 1), solution)


def test_residual_and_locks_agree_on_small_cvrp(rng):
    """N = 7: both prefix modes reach the same (optimal) objective over many prefixes."""
    locks = OrToolsSolver(prefix_mode="locks", time_limit=None, solution_limit=300)
    residual = OrToolsSolver(prefix_mode="residual", time_limit=None, solution_limit=300)
    for seed in range(10):
        inst = generate("cvrp", 7, seed)
        prefix = completable_prefix(inst, rng, seed)
        assert (
            residual.solve(inst, prefix).scaled_objective
            == locks.solve(inst, prefix).scaled_objective
        )
