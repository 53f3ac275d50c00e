"""Representative values and their comparison on hand-computed routes, for every problem."""

from __future__ import annotations

import numpy as np
import pytest

from rex.explain.values import EdgeIntention, compare, route_values
from rex.problems.cvrp import CVRPInstance
from rex.problems.pctsp import PCTSPInstance
from rex.problems.pctsptw import PCTSPTWInstance
from rex.problems.tsptw import TSPTWInstance

LINE = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0]])  # nodes on a line
MATRIX = np.abs(np.arange(4)[:, None] - np.arange(4)[None, :]).astype(float)  # d(i, j) = |i - j|


def intentions(route, names):
    """EdgeIntention per edge of one route, with the given class names."""
    return (
        tuple(EdgeIntention(t + 1, route[t], route[t + 1], name) for t, name in enumerate(names)),
    )


def tsptw(open2=0.0):
    windows = np.array([[0, 100], [0, 100], [open2, 100], [0, 100]], dtype=float)
    return TSPTWInstance(travel_time=MATRIX, windows=windows)


def test_tsptw_values_by_hand():
    """Route 0-1-2-3-0 with node 2 opening at 5: wait 3 there, back at 9; step 2 is edge 1->2."""
    route = (0, 1, 2, 3, 0)
    names = ["route_length", "time_window", "route_length", "time_window"]
    values = route_values(tsptw(open2=5.0), [route], 0, 2, intentions(route, names))
    assert values.edge == (1, 2)
    assert values.short_term_length == 2.0  # 0->1->2
    assert values.short_term_time == 5.0  # service starts when node 2 opens
    assert values.long_term_length == 6.0 and values.return_time == 9.0
    assert values.waiting == 3.0
    assert values.arrivals == (0.0, 1.0, 2.0, 6.0, 9.0)
    # the explained edge (step 2) is excluded: steps 3 and 4 follow
    assert values.class_ratio == {"route_length": 0.5, "time_window": 0.5}
    assert values.feasibility_ratio == 1.0 and values.missed_windows == ()


def test_tsptw_comparison_signs_say_what_the_counterfactual_costs():
    """CF 0-1-3-2-0 vs actual 0-1-2-3-0 (both length 6): +1 travel at the next stop."""
    instance = tsptw()
    actual = route_values(
        instance, [(0, 1, 2, 3, 0)], 0, 2, intentions((0, 1, 2, 3, 0), ["route_length"] * 4)
    )
    cf = route_values(
        instance, [(0, 1, 3, 2, 0)], 0, 2, intentions((0, 1, 3, 2, 0), ["time_window"] * 4)
    )
    c = compare(actual, cf)
    assert c.extra_short_term_length_if_cf == 1.0  # 0->1->3 is 3, 0->1->2 is 2
    assert c.extra_length_if_cf == 0.0
    assert c.extra_short_term_time_if_cf == 1.0
    assert c.class_ratio_change_if_cf == {"route_length": -1.0, "time_window": 1.0}
    assert c.newly_missed_if_cf == () and c.extra_prize_if_cf is None


def test_tsptw_missed_customer_lowers_the_feasibility_ratio():
    """A CF that skips node 3: it is newly missed and 1 of the 2 open customers is reached."""
    instance = tsptw()
    actual = route_values(
        instance, [(0, 1, 2, 3, 0)], 0, 2, intentions((0, 1, 2, 3, 0), ["route_length"] * 4)
    )
    cf = route_values(
        instance, [(0, 1, 2, 0)], 0, 2, intentions((0, 1, 2, 0), ["route_length"] * 3)
    )
    assert cf.feasibility_ratio == pytest.approx(0.5)
    assert cf.missed_windows == (3,)
    c = compare(actual, cf)
    assert c.newly_missed_if_cf == (3,) and c.feasibility_ratio_change_if_cf == pytest.approx(-0.5)
    assert c.extra_length_if_cf == pytest.approx(4.0 - 6.0)


def test_pctsp_prize_penalty_and_skipped_by_hand():
    """Route 0-1-2-0 collects 0.5 + 0.3, leaves node 3's penalty 0.3 open; length 0.4."""
    instance = PCTSPInstance(
        coords=LINE,
        prizes=np.array([0, 0.5, 0.3, 0.4]),
        penalties=np.array([0, 0.1, 0.2, 0.3]),
        min_prize=0.6,
    )
    route = (0, 1, 2, 0)
    values = route_values(instance, [route], 0, 1, intentions(route, ["prize_penalty"] * 3))
    assert values.prize == pytest.approx(0.8) and values.penalty == pytest.approx(0.3)
    assert values.skipped == (3,)
    assert values.objective == pytest.approx(0.4 + 0.3)
    assert values.feasibility_ratio == pytest.approx(2 / 3)  # nodes 1, 2 of the open 1, 2, 3
    full = (0, 1, 2, 3, 0)
    other = route_values(instance, [full], 0, 1, intentions(full, ["route_length"] * 4))
    c = compare(values, other)
    assert c.extra_prize_if_cf == pytest.approx(0.4)
    assert c.extra_penalty_if_cf == pytest.approx(-0.3)
    assert c.newly_reached_if_cf == (3,) and c.extra_length_if_cf == pytest.approx(0.6 - 0.4)


def test_pctsptw_has_both_time_and_prize_values():
    """A PCTSPTW route's values hold both its times and its prizes."""
    instance = PCTSPTWInstance(
        coords=LINE,
        prizes=np.array([0, 0.5, 0.3, 0.4]),
        penalties=np.array([0, 0.1, 0.2, 0.3]),
        min_prize=0.6,
        windows=np.array([[0, 10], [0.5, 10], [0, 10], [0, 10]], dtype=float),
    )
    route = (0, 1, 2, 0)
    values = route_values(instance, [route], 0, 2, intentions(route, ["route_length"] * 3))
    assert values.short_term_time == pytest.approx(0.6)  # waits at 1 until 0.5, then 0.1 on
    assert values.waiting == pytest.approx(0.4)
    assert values.prize == pytest.approx(0.8) and values.missed_windows == ()  # may skip 3


def test_cvrp_trips_loads_and_later_vehicles_count_as_reaching():
    """A CVRP route's values count its trips and loads, later vehicles' customers as reached."""
    instance = CVRPInstance(coords=LINE, demands=np.array([0, 3, 2, 4]), capacity=6)
    routes = [(0, 1, 2, 0), (0, 3, 0)]
    labels = (
        intentions(routes[0], ["route_length", "capacity", "route_length"])[0],
        intentions(routes[1], ["route_length", "route_length"])[0],
    )
    values = route_values(instance, routes, 0, 1, labels)
    assert values.trips == 2 and values.loads == (5, 4)
    assert values.feasibility_ratio == 1.0  # node 3 is served by the second vehicle
    assert values.long_term_length == pytest.approx(0.4 + 0.6)
    assert values.class_ratio == {"capacity": 0.5, "route_length": 0.5}
    one_each = [(0, 1, 0), (0, 2, 0), (0, 3, 0)]
    other = route_values(
        instance, one_each, 0, 1, tuple(intentions(r, ["route_length"] * 2)[0] for r in one_each)
    )
    assert compare(values, other).extra_trips_if_cf == 1
