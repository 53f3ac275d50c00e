"""Representative values of a route around one edge (paper §3.2), per problem.

For the explained edge ``e_t`` (1-based step ``t``, ``route[t-1] -> route[t]``)
of a route ``π`` with ``T`` edges and intentions ``y``:

short-term
    the state right after the edge, at ``route[t]``: cumulative length and,
    with time windows, the service start there (arrival plus waiting);
long-term
    the final state: total length / objective, and the return time;
class ratio
    the share of each intention among the edges *after* ``e_t``
    (``t+1 .. T``; the explained edge itself is excluded, as in the paper's
    definition — the reference code included it);
feasibility ratio
    customers visited from ``route[t]`` on, over the customers not yet
    visited before ``route[t]``: below 1 when the route can no longer reach
    some of them (or, for prize collection, chooses not to).

Plus what a user of each problem asks about: arrivals, waiting and missed
windows (TSPTW, PCTSPTW); prize, penalty and skipped customers (PCTSP,
PCTSPTW); distance, trips and loads (CVRP).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rex.problems.base import RoutingInstance


@dataclass(frozen=True)
class EdgeIntention:
    """The intention of one edge: its class, and the classifier's probability when there is one."""

    step: int
    tail: int
    head: int
    intention: str
    probability: float | None = None


@dataclass(frozen=True)
class RouteValues:
    """Representative values of one solution around its explained edge.

    Times and lengths are in the instance's units (seconds for the Kyoto matrix).
    Fields a problem has no use for are ``None``.
    """

    vehicle: int
    step: int
    edge: tuple[int, int]
    short_term_length: float
    long_term_length: float
    objective: float
    class_ratio: dict[str, float]
    feasibility_ratio: float
    intentions: tuple[tuple[EdgeIntention, ...], ...]
    # time windows
    short_term_time: float | None = None
    return_time: float | None = None
    waiting: float | None = None
    arrivals: tuple[float, ...] | None = None  # aligned with the explained vehicle's route
    missed_windows: tuple[int, ...] = ()
    # prize collecting
    prize: float | None = None
    penalty: float | None = None
    skipped: tuple[int, ...] = ()
    # capacity
    trips: int | None = None
    loads: tuple[int, ...] = field(default_factory=tuple)


def route_values(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    vehicle: int,
    step: int,
    intentions: tuple[tuple[EdgeIntention, ...], ...],
) -> RouteValues:
    """Representative values of ``routes`` around edge ``step`` of route ``vehicle``."""
    evaluation = instance.evaluate(routes)
    route = tuple(routes[vehicle])
    states = evaluation.states[vehicle]
    following = [e.intention for e in intentions[vehicle][step:]]
    names = sorted({e.intention for r in intentions for e in r})
    ratio = {name: following.count(name) / len(following) for name in names} if following else {}
    earlier = {v for r in routes[:vehicle] for v in r}
    before = set(route[:step]) | earlier
    open_customers = [j for j in range(1, instance.num_nodes) if j not in before]
    visited_after = {v for v in route[step:] if v != 0}
    if instance.multi_vehicle:  # later vehicles also serve the open customers
        visited_after |= {v for r in routes[vehicle + 1 :] for v in r if v != 0}
    feasibility = len(visited_after) / len(open_customers) if open_customers else 1.0
    values = {
        "vehicle": vehicle,
        "step": step,
        "edge": (route[step - 1], route[step]),
        "short_term_length": float(states.length[step]),
        "long_term_length": float(evaluation.length),
        "objective": float(evaluation.objective),
        "class_ratio": ratio,
        "feasibility_ratio": feasibility,
        "intentions": intentions,
    }
    if states.time is not None:
        values["short_term_time"] = float(states.time[step])
        values["return_time"] = float(states.arrival[-1])
        values["waiting"] = float(np.sum(states.time - states.arrival))
        values["arrivals"] = tuple(float(a) for a in states.arrival)
        if instance.visits_all:
            values["missed_windows"] = tuple(evaluation.unvisited)
    if states.prize is not None:
        values["prize"] = float(states.prize[-1])
        values["penalty"] = float(states.penalty[-1])
        values["skipped"] = tuple(evaluation.unvisited)
    if instance.has_capacity:
        values["trips"] = len(routes)
        values["loads"] = tuple(int(instance.demands[list(r)].sum()) for r in routes)
    return RouteValues(**values)


@dataclass(frozen=True)
class Comparison:
    """Counterfactual minus actual; each field name says the sign (``extra_*_if_cf`` > 0: CF costs more)."""

    extra_short_term_length_if_cf: float
    extra_length_if_cf: float
    extra_objective_if_cf: float
    feasibility_ratio_change_if_cf: float
    class_ratio_change_if_cf: dict[str, float]
    extra_short_term_time_if_cf: float | None = None
    extra_return_time_if_cf: float | None = None
    extra_waiting_if_cf: float | None = None
    newly_missed_if_cf: tuple[int, ...] = ()
    newly_reached_if_cf: tuple[int, ...] = ()
    extra_prize_if_cf: float | None = None
    extra_penalty_if_cf: float | None = None
    extra_trips_if_cf: int | None = None


def _minus(cf, actual):
    return None if cf is None or actual is None else cf - actual


def compare(actual: RouteValues, cf: RouteValues) -> Comparison:
    """What changes when the counterfactual edge is taken instead of the actual one."""
    missed_actual = set(actual.missed_windows) | set(actual.skipped)
    missed_cf = set(cf.missed_windows) | set(cf.skipped)
    names = sorted(set(actual.class_ratio) | set(cf.class_ratio))
    return Comparison(
        extra_short_term_length_if_cf=cf.short_term_length - actual.short_term_length,
        extra_length_if_cf=cf.long_term_length - actual.long_term_length,
        extra_objective_if_cf=cf.objective - actual.objective,
        feasibility_ratio_change_if_cf=cf.feasibility_ratio - actual.feasibility_ratio,
        class_ratio_change_if_cf={
            n: cf.class_ratio.get(n, 0.0) - actual.class_ratio.get(n, 0.0) for n in names
        },
        extra_short_term_time_if_cf=_minus(cf.short_term_time, actual.short_term_time),
        extra_return_time_if_cf=_minus(cf.return_time, actual.return_time),
        extra_waiting_if_cf=_minus(cf.waiting, actual.waiting),
        newly_missed_if_cf=tuple(sorted(missed_cf - missed_actual)),
        newly_reached_if_cf=tuple(sorted(missed_actual - missed_cf)),
        extra_prize_if_cf=_minus(cf.prize, actual.prize),
        extra_penalty_if_cf=_minus(cf.penalty, actual.penalty),
        extra_trips_if_cf=_minus(cf.trips, actual.trips),
    )
