"""Travel-time matrices that break the triangle inequality: pruning stays a true relaxation.

Random asymmetric matrices with service times and a depot that opens after 0;
the exact labels are checked against brute-force enumeration, the two
annotation strategies against each other, and every solver against instances
that are feasible by construction.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rex.annotate import annotate
from rex.problems import PCTSPTWInstance, TSPTWInstance
from rex.problems.scaling import IntegerData
from rex.solvers import make_solver


def random_instance(seed: int, customers: int = 5, *, prize_collecting: bool = False):
    """A non-metric instance whose windows are built around a random tour (so it is feasible)."""
    rng = np.random.default_rng(seed)
    n = customers + 1
    travel = rng.integers(1, 12, size=(n, n)).astype(float)
    travel[rng.random((n, n)) < 0.3] *= 4  # long direct arcs that a detour beats
    np.fill_diagonal(travel, 0.0)
    service = np.concatenate(([0.0], rng.integers(0, 3, size=customers).astype(float)))
    opening = float(rng.integers(1, 5))
    windows = np.zeros((n, 2))
    windows[0] = (opening, 500.0)
    time, previous = opening, 0
    for node in rng.permutation(np.arange(1, n)):
        time += service[previous] + travel[previous, node]
        windows[node] = (time - rng.integers(0, 8), time + rng.integers(0, 6))
        previous = node
    kwargs = {"travel_time": travel, "windows": windows, "service_time": service}
    if not prize_collecting:
        return TSPTWInstance(**kwargs)
    prizes = np.concatenate(([0.0], rng.integers(1, 4, size=customers).astype(float)))
    penalties = np.concatenate(([0.0], rng.integers(1, 20, size=customers).astype(float)))
    return PCTSPTWInstance(
        **kwargs, prizes=prizes, penalties=penalties, min_prize=float(prizes.sum() / 2)
    )


def shortest_transit(instance) -> np.ndarray:
    """Independent all-pairs earliest transit (service + travel), by repeated relaxation."""
    n = instance.num_nodes
    best = instance.service_time[:, None] + instance.distances
    for _ in range(n):
        for i, j, k in itertools.product(range(n), repeat=3):
            best[i, j] = min(best[i, j], best[i, k] + best[k, j]) if i != j else 0.0
    return best


def oracle_labels(instance, route) -> list[int]:
    """Labels by enumeration: the first compared problem with an optimal order taking the edge."""
    data = IntegerData(instance)
    transit, n = shortest_transit(instance), instance.num_nodes
    compared = ["tsp"] if instance.problem == "tsptw" else ["tsp", "tsptw"]

    def arrival_ok(order) -> bool:
        start = data.windows[0, 0]
        for a, b in itertools.pairwise(order):
            arrival = start + data.travel[a, b]
            if arrival > data.windows[b, 1]:
                return False
            start = max(arrival, data.windows[b, 0])
        return True

    labels = []
    for t in range(1, len(route)):
        prefix = route[:t]
        states, _ = instance.walk(prefix)
        now = states.time[-1]
        kept = [j for j in range(1, n) if j not in prefix]
        kept = [j for j in kept if now + transit[prefix[-1], j] <= instance.windows[j, 1] + 1e-9]
        label = len(compared)
        for k, kind in enumerate(compared):
            tours = [(*prefix, *rest, 0) for rest in itertools.permutations(kept)]
            if kind == "tsptw":
                tours = [o for o in tours if arrival_ok(o)]
            if not tours:
                continue
            costs = [data.route_cost(o) for o in tours]
            best = min(costs)
            if any(c == best and o[t] == route[t] for o, c in zip(tours, costs, strict=True)):
                label = k
                break
        labels.append(label)
    return labels


@pytest.mark.parametrize("seed", range(12))
def test_tsptw_labels_match_enumeration_and_both_strategies(seed):
    """On non-metric TSPTW instances exact labels match enumeration, fast and per-step alike."""
    inst = random_instance(seed)
    route = make_solver("exact_tsptw").solve(inst).route
    fast = annotate(inst, [route], "exact", strategy="fast").labels[0]
    per_step = annotate(inst, [route], "exact", strategy="per_step").labels[0]
    assert fast == per_step
    assert list(fast) == oracle_labels(inst, route)


@pytest.mark.parametrize("seed", range(8))
def test_pctsptw_labels_match_enumeration_and_both_strategies(seed):
    """On non-metric PCTSPTW instances exact labels match enumeration, fast and per-step alike."""
    inst = random_instance(100 + seed, prize_collecting=True)
    route = make_solver("ortools", time_limit=None, solution_limit=200).solve(inst).route
    fast = annotate(inst, [route], "exact", strategy="fast").labels[0]
    per_step = annotate(inst, [route], "exact", strategy="per_step").labels[0]
    assert fast == per_step
    assert list(fast) == oracle_labels(inst, route)


@pytest.mark.parametrize("seed", range(6))
def test_pyvrp_prize_model_is_optimal_on_road_like_matrices(seed):
    """Asymmetric times, service times, a late depot opening: PyVRP's value is the optimum."""
    from tests.solvers.test_pyvrp import prize_brute_force

    inst = random_instance(300 + seed, prize_collecting=True)
    solution = make_solver("pyvrp", iterations=200).solve(inst)
    assert inst.evaluate(solution.routes).feasible
    assert solution.scaled_objective == prize_brute_force(inst, (0,))


@pytest.mark.parametrize("solver", ["exact_tsptw", "ortools", "pyvrp"])
def test_solvers_never_refuse_an_instance_feasible_by_construction(solver):
    """Every TSPTW solver solves non-metric instances feasible by construction."""
    options = {"time_limit": None, "solution_limit": 100} if solver == "ortools" else {}
    chosen = make_solver(solver, **options)
    for seed in range(20):
        inst = random_instance(200 + seed)
        solution = chosen.solve(inst)
        assert inst.evaluate(solution.routes).feasible


def test_a_detour_that_beats_a_late_direct_arc_keeps_the_customer():
    """The issue's reproducer: (0, 1, 2, 3, 0) is feasible although 1 -> 3 directly is late."""
    m = [[0, 1, 3, 1], [1, 0, 2, 6], [6, 3, 0, 1], [6, 1, 1, 0]]
    w = [[0, 100], [0, 2], [0, 5], [0, 5]]
    assert make_solver("exact_tsptw").solve(
        TSPTWInstance(travel_time=m, windows=w), (0, 1)
    ).route == (
        0,
        1,
        2,
        3,
        0,
    )
    inst = PCTSPTWInstance(
        travel_time=m, windows=w, prizes=[0, 1, 1, 1], penalties=[0, 1, 1, 1], min_prize=1
    )
    assert annotate(inst, [(0, 1, 0)], "exact").labels == ((1, 2),)
    tiny = TSPTWInstance(
        travel_time=[[0, 1, 6], [1, 0, 1], [1, 1, 0]], windows=[[0, 100], [0, 5], [0, 3]]
    )
    for name in ("exact_tsptw", "ortools"):
        options = {"time_limit": None, "solution_limit": 30} if name == "ortools" else {}
        assert make_solver(name, **options).solve(tiny).route == (0, 1, 2, 0)
