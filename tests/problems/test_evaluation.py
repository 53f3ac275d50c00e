"""Route evaluation: objectives, named violations and per-step states on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from rex.errors import RouteError
from rex.problems import (
    CVRPInstance,
    PCTSPInstance,
    PCTSPTWInstance,
    TSPInstance,
    TSPTWInstance,
    split_flat_route,
)

# unit square, depot at the origin: every side is 1, diagonals sqrt(2)
SQUARE = [[0, 0], [0, 1], [1, 1], [1, 0]]


def test_tsp_length_is_sum_of_edges():
    """A TSP tour's objective is the sum of its edge lengths."""
    inst = TSPInstance(coords=SQUARE)
    assert inst.evaluate([(0, 1, 2, 3, 0)]).objective == pytest.approx(4.0)
    assert inst.evaluate([(0, 2, 1, 3, 0)]).objective == pytest.approx(2 + 2 * np.sqrt(2))


def test_tsptw_times_include_waiting_and_service():
    """Arrival = previous start + service + travel; start = max(arrival, open)."""
    inst = TSPTWInstance(
        coords=SQUARE,
        windows=[[0, 20], [3, 5], [0, 10], [0, 10]],
        service_time=[0, 0.5, 0, 0],
    )
    ev = inst.evaluate([(0, 1, 2, 3, 0)])
    states = ev.states[0]
    assert ev.feasible and ev.objective == pytest.approx(4.0)  # waiting and service are not length
    assert states.arrival.tolist() == pytest.approx([0, 1, 4.5, 5.5, 6.5])
    assert states.time.tolist() == pytest.approx([0, 3, 4.5, 5.5, 6.5])
    assert states.waiting.tolist() == pytest.approx([0, 2, 0, 0, 0])


def test_tsptw_late_arrival_names_node_and_time():
    """Arriving after a window closes is infeasible, naming the node and the arrival time."""
    inst = TSPTWInstance(coords=SQUARE, windows=[[0, 20], [0, 10], [0, 10], [0, 1.5]])
    ev = inst.evaluate([(0, 1, 2, 3, 0)])
    assert not ev.feasible
    assert ev.violation.constraint == "time_window" and ev.violation.node == 3
    assert "node 3 is reached at 3" in ev.violation.message


def test_tsptw_late_return_to_depot_is_a_violation():
    """Coming back to the depot after its window closes is a violation at the last position."""
    inst = TSPTWInstance(coords=SQUARE, windows=[[0, 3.5], [0, 10], [0, 10], [0, 10]])
    ev = inst.evaluate([(0, 1, 2, 3, 0)])
    assert ev.violation.node == 0 and ev.violation.position == 4


def test_tsptw_arrival_exactly_at_close_is_feasible():
    """A window's closing time is inside the window."""
    inst = TSPTWInstance(coords=SQUARE, windows=[[0, 4], [0, 1], [0, 2], [0, 3]])
    assert inst.evaluate([(0, 1, 2, 3, 0)]).feasible


def test_tsptw_with_asymmetric_matrix():
    """A travel-time matrix is read in its direction: i -> j need not cost j -> i."""
    matrix = [[0, 2, 9], [9, 0, 3], [1, 9, 0]]
    inst = TSPTWInstance(travel_time=matrix, windows=[[0, 100], [0, 100], [0, 100]])
    assert inst.evaluate([(0, 1, 2, 0)]).objective == pytest.approx(6.0)
    assert inst.evaluate([(0, 2, 1, 0)]).objective == pytest.approx(27.0)


def test_missing_customer_is_a_coverage_violation():
    """A TSP route that leaves a customer out is a coverage violation listing it."""
    inst = TSPInstance(coords=SQUARE)
    ev = inst.evaluate([(0, 1, 3, 0)])
    assert ev.violation.constraint == "coverage" and ev.unvisited == (2,)


def _pctsp(min_prize=0.5):
    return PCTSPInstance(
        coords=SQUARE, prizes=[0, 0.3, 0.4, 0.2], penalties=[0, 1.0, 2.0, 4.0], min_prize=min_prize
    )


def test_pctsp_objective_adds_skipped_penalties():
    """A PCTSP objective is the route length plus the penalties of the skipped customers."""
    ev = _pctsp().evaluate([(0, 1, 2, 0)])
    assert ev.feasible and ev.unvisited == (3,)
    assert ev.objective == pytest.approx(1 + 1 + np.sqrt(2) + 4.0)
    assert ev.extras == pytest.approx({"prize": 0.7, "penalty": 4.0})


def test_pctsp_states_prize_collected_and_penalty_open():
    """PCTSP states carry the prize collected and the penalty still open at each step."""
    states = _pctsp().evaluate([(0, 1, 2, 0)]).states[0]
    assert states.prize.tolist() == pytest.approx([0, 0.3, 0.7, 0.7])
    assert states.penalty.tolist() == pytest.approx([7.0, 6.0, 4.0, 4.0])


def test_pctsp_min_prize_violation():
    """A PCTSP route short of min_prize is a violation naming both amounts."""
    ev = _pctsp(min_prize=0.65).evaluate([(0, 1, 3, 0)])
    assert (
        ev.violation.constraint == "min_prize"
        and "0.5 is below min_prize 0.65" in ev.violation.message
    )


def test_pctsp_empty_route_pays_every_penalty():
    """With no prize to reach, staying at the depot is feasible and pays every penalty."""
    ev = _pctsp(min_prize=0.0).evaluate([(0, 0)])
    assert ev.feasible and ev.objective == pytest.approx(7.0)


def test_pctsptw_combines_windows_and_prizes():
    """PCTSPTW checks windows first and scores a feasible route as PCTSP does."""
    inst = PCTSPTWInstance(
        coords=SQUARE,
        prizes=[0, 0.3, 0.4, 0.2],
        penalties=[0, 1.0, 2.0, 4.0],
        min_prize=0.5,
        windows=[[0, 10], [0, 10], [0, 1.5], [0, 10]],
    )
    assert inst.evaluate([(0, 1, 2, 0)]).violation.constraint == "time_window"
    ev = inst.evaluate([(0, 2, 3, 0)])
    assert ev.feasible and ev.objective == pytest.approx(np.sqrt(2) + 2 + 1.0)


def _cvrp():
    return CVRPInstance(coords=SQUARE, demands=[0, 4, 5, 3], capacity=8)


def test_cvrp_states_and_objective_over_vehicles():
    """A CVRP objective adds every vehicle's length; each vehicle's states track its load left."""
    ev = _cvrp().evaluate(split_flat_route((0, 1, 3, 0, 2, 0)))
    assert ev.feasible and len(ev.states) == 2
    assert ev.objective == pytest.approx((1 + np.sqrt(2) + 1) + 2 * np.sqrt(2))
    assert ev.states[0].remaining_capacity.tolist() == [8, 4, 1, 1]


def test_cvrp_overload_names_node_and_vehicle():
    """An overloaded vehicle is a capacity violation naming the vehicle, the node and the load."""
    ev = _cvrp().evaluate(split_flat_route((0, 1, 2, 0, 3, 0)))
    assert ev.violation.constraint == "capacity"
    assert ev.violation.vehicle == 0 and ev.violation.node == 2
    assert "load 9 exceeds capacity 8" in ev.violation.message


@pytest.mark.parametrize(
    ("routes", "message"),
    [
        ([(1, 2, 3, 0)], "must start and end at the depot"),
        ([(0, 1, 2, 3)], "must start and end at the depot"),
        ([(0, 1, 2, 1, 3, 0)], "customer 1 is visited twice"),
        ([(0, 1, 7, 0)], "names node 7, but the instance has nodes 0..3"),
        ([(0, 1, 0, 2, 3, 0)], "visits the depot in the middle"),
        ([(0, 1, 0), (0, 2, 3, 0)], "tsp has one vehicle, got 2 routes"),
        ([], "needs at least one route"),
    ],
)
def test_malformed_routes_are_errors(routes, message):
    """Routes that are not routes of the instance raise RouteError with what is wrong."""
    with pytest.raises(RouteError, match=message):
        TSPInstance(coords=SQUARE).evaluate(routes)


def test_cvrp_customer_in_two_vehicles_is_an_error():
    """A customer in two vehicles' routes is an error naming both routes."""
    with pytest.raises(RouteError, match=r"customer 2 is visited twice \(route 0 and route 1\)"):
        _cvrp().evaluate([(0, 1, 2, 0), (0, 2, 3, 0)])
