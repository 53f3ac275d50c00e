"""Inputs of many instances at once: identical to one instance at a time, errors named."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from rex.errors import InstanceError, RexError
from rex.model import examples_from_many, examples_from_routes
from rex.problems import generate
from rex.problems.tsptw import TSPTWInstance


def _assert_same(many, one_by_one):
    assert len(many) == len(one_by_one)
    for a, b in zip(many, one_by_one, strict=True):
        assert a.node_features.dtype == b.node_features.dtype == np.float32
        assert np.array_equal(a.node_features, b.node_features)
        assert a.pieces == b.pieces
        for field in ("tails", "heads", "states"):
            left, right = getattr(a, field), getattr(b, field)
            assert len(left) == len(right)
            for x, y in zip(left, right, strict=True):
                assert x.dtype == y.dtype and x.shape == y.shape
                assert np.array_equal(x, y), field
        if b.labels is None:
            assert a.labels is None
        else:
            assert all(np.array_equal(x, y) for x, y in zip(a.labels, b.labels, strict=True))


def _random_tsptw(seed: int) -> tuple[TSPTWInstance, tuple[int, ...]]:
    """A TSPTW instance with service times and windows below 0, and a random (late) tour."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 9))
    opens = rng.uniform(-0.5, 2.0, size=n)
    windows = np.column_stack([opens, opens + rng.uniform(0.1, 1.0, size=n)])
    windows[0] = (0.0, 50.0)
    instance = TSPTWInstance(
        coords=rng.uniform(size=(n, 2)), windows=windows, service_time=rng.uniform(0, 0.2, n)
    )
    return instance, (0, *(rng.permutation(n - 1) + 1).tolist(), 0)


def test_tsptw_features_equal_the_one_route_walk_bit_for_bit():
    """Mixed sizes, waiting, service times, clipped windows: the vectorised walk's values are exact."""
    pairs = [_random_tsptw(seed) for seed in range(60)]
    pairs += [generate("tsptw", 20, seed, with_tour=True) for seed in range(5)]
    instances = [i for i, _ in pairs]
    routes = [[tuple(r)] for _, r in pairs]
    labels = [[tuple(int(v) % 2 for v in r[1:])] for _, r in pairs]
    expected = [
        examples_from_routes(i, r, lab) for i, r, lab in zip(instances, routes, labels, strict=True)
    ]
    _assert_same(examples_from_many(instances, routes, labels), expected)


@pytest.mark.parametrize("problem", ["pctsp", "pctsptw"])
def test_prize_collecting_features_equal_the_one_route_walk_bit_for_bit(problem):
    """Subset tours of many lengths (a depot-only return included): prizes, penalties, times exact."""
    rng = np.random.default_rng(7)
    instances, routes = [], []
    for seed in range(40):
        instance = generate(problem, int(rng.integers(3, 9)), seed)
        if problem == "pctsptw":  # service times make the walk wait and carry on differently
            data = instance.to_dict() | {"service_time": rng.uniform(0, 0.3, instance.num_nodes)}
            instance = type(instance).from_dict(data)
        visited = rng.permutation(instance.num_nodes - 1)[
            : int(rng.integers(0, instance.num_nodes))
        ]
        instances.append(instance)
        routes.append([(0, *(visited + 1).tolist(), 0)])
    expected = [examples_from_routes(i, r) for i, r in zip(instances, routes, strict=True)]
    _assert_same(examples_from_many(instances, routes), expected)


def test_other_problems_and_several_vehicles_keep_their_one_instance_inputs():
    """PCTSP and multi-vehicle CVRP (the one-instance path, joined or not) come back in order."""
    pctsp = [generate("pctsp", 6, seed) for seed in range(3)]
    cvrp = generate("cvrp", 8, 4)
    vehicles = [(0, 1, 2, 3, 0), (0, 4, 5, 0), (0, 6, 7, 8, 0)]
    instances = [pctsp[0], cvrp, pctsp[1], pctsp[2]]
    routes = [[(*tuple(range(7)), 0)], vehicles, [(0, 2, 4, 6, 1, 0)], [(0, 3, 0)]]
    for join in (True, False):
        expected = [
            examples_from_routes(i, r, join_vehicles=join)
            for i, r in zip(instances, routes, strict=True)
        ]
        _assert_same(examples_from_many(instances, routes, join_vehicles=join), expected)


def test_a_node_outside_the_instance_is_named():
    """Node 9 on a 5-node instance: the error gives the instance, the node and the range."""
    instance = generate("tsptw", 4, 1)
    with pytest.raises(RexError, match=r"instance 1: .* node 9 at position 2; expected ids 0..4"):
        examples_from_many([instance, instance], [[(0, 1, 2, 3, 4, 0)], [(0, 1, 9, 3, 4, 0)]])


def test_label_and_count_mismatches_are_refused():
    """Labels of the wrong length, or fewer route sets than instances, are errors with the counts."""
    instance = generate("tsptw", 4, 1)
    with pytest.raises(RexError, match=r"instance 0: 1 route of 5 edges .* lengths \[4\]"):
        examples_from_many([instance], [[(0, 1, 2, 3, 4, 0)]], [[(0, 1, 0, 1)]])
    with pytest.raises(RexError, match="1 route sets for 2 instances"):
        examples_from_many([instance, instance], [[(0, 1, 2, 3, 4, 0)]])
    with pytest.raises(RexError, match="has no edge"):
        examples_from_many([instance], [[(0,)]])


def test_a_matrix_only_instance_fails_as_it_does_alone():
    """Without coordinates the features cannot be built: the one-instance error, not a crash."""
    matrix = np.ones((3, 3)) - np.eye(3)
    instance = TSPTWInstance(travel_time=matrix, windows=[[0, 100], [0, 50], [0, 50]])
    with pytest.raises(InstanceError, match="need coords"):
        examples_from_many([instance], [[(0, 1, 2, 0)]])
