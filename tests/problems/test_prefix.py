"""Prefix validation rejects bad prefixes before any solver runs, naming the node."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rex.errors import RouteError
from rex.problems import CVRPInstance, TSPInstance, TSPTWInstance, join_routes, split_flat_route

SQUARE = [[0, 0], [0, 1], [1, 1], [1, 0]]


@pytest.mark.parametrize(
    ("prefix", "message"),
    [
        ((), "must start at the depot"),
        ((2, 1), "must start at the depot"),
        ((0, 1, 1), "visits node 1 twice"),
        ((0, 4), "names node 4, but the instance has nodes 0..3"),
        ((0, -1), "names node -1"),
        ((0, 1, 0, 2), "returns to the depot at position 2; tsp has one vehicle"),
    ],
)
def test_bad_prefixes_name_the_offending_node(prefix, message):
    """A prefix off the depot, repeating or naming a missing node says which node and where."""
    with pytest.raises(RouteError, match=message):
        TSPInstance(coords=SQUARE).check_prefix(prefix)


def test_prefix_breaking_a_window_is_rejected():
    """A prefix that misses a window is rejected with the arrival time."""
    inst = TSPTWInstance(coords=SQUARE, windows=[[0, 10], [0, 10], [0, 1.5], [0, 10]])
    with pytest.raises(RouteError, match="infeasible: node 2 is reached at 2"):
        inst.check_prefix((0, 1, 2))


def test_prefix_breaking_capacity_is_rejected():
    """A prefix that overloads a vehicle, or has an empty vehicle route, is rejected."""
    inst = CVRPInstance(coords=SQUARE, demands=[0, 4, 5, 3], capacity=8)
    with pytest.raises(RouteError, match="load 9 exceeds capacity 8 at node 2"):
        inst.check_prefix((0, 1, 2))
    assert inst.check_prefix((0, 1, 3, 0, 2)) == (0, 1, 3, 0, 2)
    with pytest.raises(RouteError, match="empty vehicle route"):
        inst.check_prefix((0, 0, 2))


def test_prefix_state_is_the_open_vehicles_state():
    """The prefix's state is that of its last, open vehicle."""
    inst = CVRPInstance(coords=SQUARE, demands=[0, 4, 5, 3], capacity=8)
    assert inst.prefix_state((0, 1, 3, 0, 2)).remaining_capacity[-1] == 3
    assert inst.prefix_state((0, 1, 3, 0)).remaining_capacity[-1] == 8


@settings(max_examples=60, deadline=None)
@given(st.permutations(list(range(1, 9))), st.integers(0, 8))
def test_any_permutation_prefix_is_valid_for_tsp(order, cut):
    """Every prefix of a permutation passes; adding one of its nodes again fails."""
    inst = TSPInstance.generate(8, 0)
    prefix = (0, *order[:cut])
    assert inst.check_prefix(prefix) == prefix
    if cut:
        with pytest.raises(RouteError, match="twice"):
            inst.check_prefix((*prefix, order[0]))


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.lists(st.integers(1, 30), min_size=1, max_size=5, unique=True), min_size=1, max_size=4
    )
)
def test_split_and_join_are_inverse(routes):
    """join(split(flat)) == flat for flat routes made of non-empty vehicle routes."""
    seen, clean = set(), []
    for route in routes:
        route = [v for v in route if v not in seen]
        seen.update(route)
        if route:
            clean.append((0, *route, 0))
    if not clean:
        return
    flat = join_routes(clean)
    assert split_flat_route(flat) == tuple(clean)
    assert join_routes(split_flat_route(flat)) == flat


def test_split_flat_route_needs_depot_ends():
    """A flat route splits at the depot and must start and end there."""
    with pytest.raises(RouteError, match="must start and end at the depot"):
        split_flat_route((0, 1, 2))
    assert np.array_equal(split_flat_route((0, 0)), ((0, 0),))
