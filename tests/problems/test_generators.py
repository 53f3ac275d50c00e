"""Generators reproduce the reference distributions and their feasibility guarantees."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rex.errors import InstanceError
from rex.problems import (
    CVRPInstance,
    PCTSPInstance,
    PCTSPTWInstance,
    TSPTWInstance,
    generate,
)
from tests.conftest import PROBLEM_NAMES


@pytest.mark.parametrize("problem", PROBLEM_NAMES)
def test_instance_depends_only_on_its_seed(problem):
    """Instance i is the same whatever was generated before it (per-instance streams)."""
    first = generate(problem, 20, 7)
    for seed in range(3):
        generate(problem, 20, seed)
    assert generate(problem, 20, 7).same_as(first)
    assert not generate(problem, 20, 8).same_as(first)


@pytest.mark.parametrize("problem", PROBLEM_NAMES)
@pytest.mark.parametrize("customers", [1, 7, 20, 50, 133])
def test_customers_count_excludes_depot(problem, customers):
    """N counts customers for every problem; coordinates lie in the unit square."""
    inst = generate(problem, customers, 0)
    assert inst.num_nodes == customers + 1
    assert inst.coords.min() >= 0 and inst.coords.max() < 1


def _tour_arrivals(inst, tour):
    states, _ = inst.walk(tour)
    return states.arrival


@pytest.mark.parametrize("customers", [20, 50])
def test_tsptw_da_silva_windows_surround_the_random_tour(customers):
    """e ~ U(D-5, D), l ~ U(D, D+5) around the random tour's arrival D; depot [0, 100]."""
    below, above = [], []
    for seed in range(60):
        inst, tour = TSPTWInstance.generate(customers, seed, with_tour=True)
        arrival = _tour_arrivals(inst, tour)
        nodes = np.array(tour[1:-1])
        d = arrival[1:-1]
        below.extend(d - inst.windows[nodes, 0])
        above.extend(inst.windows[nodes, 1] - d)
        assert tuple(inst.windows[0]) == (0.0, 100.0)
    below, above = np.array(below), np.array(above)
    assert below.min() >= 0 and below.max() <= 5 and above.min() >= 0 and above.max() <= 5
    # uniform on [0, 5]: mean 2.5, sd 5/sqrt(12) / sqrt(count)
    tol = 4 * 5 / np.sqrt(12) / np.sqrt(below.size)
    assert abs(below.mean() - 2.5) < tol and abs(above.mean() - 2.5) < tol
    assert (below > 4).mean() == pytest.approx(0.2, abs=0.05)


@pytest.mark.parametrize("distribution", ["da_silva", "cappart"])
@pytest.mark.parametrize("customers", [20, 50, 200])
def test_tsptw_random_tour_is_feasible(distribution, customers):
    """The reference guarantee: the windows admit the random tour (any N, both styles)."""
    for seed in range(20):
        inst, tour = TSPTWInstance.generate(
            customers, seed, distribution=distribution, with_tour=True
        )
        evaluation = inst.evaluate([tour])
        assert evaluation.feasible, evaluation.violation


def test_tsptw_cappart_windows_have_gap_and_size():
    """Cappart style: open within 0.1 of the previous open plus travel, size at most 1."""
    inst, tour = TSPTWInstance.generate(20, 3, distribution="cappart", with_tour=True)
    sizes = inst.windows[1:, 1] - inst.windows[1:, 0]
    assert sizes.min() >= 0 and sizes.max() <= 1.0
    for prev, node in itertools.pairwise(tour[:-1]):
        low = inst.windows[prev, 0] + inst.distances[prev, node]
        assert low <= inst.windows[node, 0] <= low + 0.1


def test_tsptw_unknown_distribution_is_named():
    """An unknown TSPTW window distribution is refused by name."""
    with pytest.raises(InstanceError, match="unknown TSPTW distribution 'nope'"):
        TSPTWInstance.generate(5, 0, distribution="nope")


@pytest.mark.parametrize(("customers", "budget"), [(20, 2.0), (50, 3.0), (100, 4.0)])
def test_pctsp_prize_and_penalty_ranges(customers, budget):
    """Prizes ~ U(0, 4/N), penalties ~ U(0, 3K/N), depot 0, min_prize = min(Σρ, 1)."""
    prizes, penalties = [], []
    for seed in range(40):
        inst = PCTSPInstance.generate(customers, seed)
        assert inst.prizes[0] == 0 and inst.penalties[0] == 0
        assert inst.min_prize == pytest.approx(min(inst.prizes.sum(), 1.0))
        assert inst.max_length == budget
        prizes.extend(inst.prizes[1:])
        penalties.extend(inst.penalties[1:])
    prizes, penalties = np.array(prizes), np.array(penalties)
    assert prizes.max() < 4 / customers and penalties.max() < 3 * budget / customers
    assert prizes.mean() == pytest.approx(2 / customers, rel=0.1)
    assert penalties.mean() == pytest.approx(1.5 * budget / customers, rel=0.1)


@pytest.mark.parametrize(("customers", "t_max"), [(20, 10.0), (50, 50.0)])
def test_pctsptw_windows_and_feasible_tour(customers, t_max):
    """t_max 10 / 50 for N = 20 / 50, depot [0, 1000], and the random tour is feasible."""
    widest = 0.0
    for seed in range(20):
        inst, tour = PCTSPTWInstance.generate(customers, seed, with_tour=True)
        assert tuple(inst.windows[0]) == (0.0, 1000.0)
        widest = max(widest, float((inst.windows[1:, 1] - inst.windows[1:, 0]).max()))
        assert inst.evaluate([tour]).feasible
    assert 0.8 * t_max < widest <= t_max


@pytest.mark.parametrize(("customers", "capacity"), [(10, 20), (20, 30), (50, 40), (100, 50)])
def test_cvrp_demands_and_capacity(customers, capacity):
    """Demands uniform on 1..9 (depot 0), capacity from the reference table."""
    demands = []
    for seed in range(30):
        inst = CVRPInstance.generate(customers, seed)
        assert inst.capacity == capacity and inst.demands[0] == 0
        demands.extend(inst.demands[1:])
    assert set(demands) == set(range(1, 10))
    assert np.mean(demands) == pytest.approx(5.0, rel=0.08)


def test_cvrp_capacity_override_gives_the_papers_value():
    """A CVRP capacity given to the generator is used as given."""
    assert CVRPInstance.generate(20, 0, capacity=20).capacity == 20


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True])
def test_bad_seed_is_named(bad):
    """A seed that is not a non-negative integer is refused."""
    with pytest.raises(InstanceError, match="seed must be a non-negative integer"):
        generate("tsp", 5, bad)


@pytest.mark.parametrize("bad", [0, -3, 2.0])
def test_bad_customer_count_is_named(bad):
    """A customer count that is not a positive integer is refused."""
    with pytest.raises(InstanceError, match="customers must be a positive integer"):
        generate("cvrp", bad, 0)


def test_unknown_problem_lists_the_known_ones():
    """An unknown problem is refused, listing the known ones."""
    with pytest.raises(InstanceError, match=r"unknown problem 'vrptw'.*'tsptw'"):
        generate("vrptw", 5, 0)
