"""Time along a route with windows, waiting and service times (TSPTW, PCTSPTW).

The vehicle leaves the depot when its window opens. At every node it arrives
after the previous node's service time plus the travel time, waits until the
window opens, and must *arrive* no later than the window closes (service may
run past the close, as in the paper's Kyoto table). The return to the depot
must arrive before the depot closes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rex.problems.validation import FEASIBILITY_TOLERANCE, Violation, as_array


def walk_times(
    route: Sequence[int],
    distances: np.ndarray,
    windows: np.ndarray,
    service_time: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, Violation | None]:
    """Arrival and service-start times along ``route`` and its first late arrival.

    Returns
    -------
    arrival, start : numpy.ndarray
        Arrival and service-start time at each position (start = max(arrival, open)).
    violation : Violation or None
        The first node reached after its window closed.
    """
    # plain Python floats in the loop: the same IEEE arithmetic as numpy scalars, without
    # numpy's per-scalar overhead on these short loops
    nodes = np.asarray(route, dtype=np.int64)
    legs = distances[nodes[:-1], nodes[1:]].tolist()
    opens, closes = windows[nodes, 0].tolist(), windows[nodes, 1].tolist()
    service = service_time[nodes].tolist()
    count = len(nodes)
    arrival_list, start_list = [opens[0]], [opens[0]]
    violation = None
    for i in range(1, count):
        arrived = start_list[-1] + service[i - 1] + legs[i - 1]
        arrival_list.append(arrived)
        start_list.append(max(arrived, opens[i]))
        if violation is None and arrived > closes[i] + FEASIBILITY_TOLERANCE:
            node = int(nodes[i])
            violation = Violation(
                "time_window",
                f"node {node} is reached at {arrived:.6g}, after its window "
                f"[{opens[i]:.6g}, {closes[i]:.6g}] closed",
                position=i,
                node=node,
            )
    arrival, start = np.array(arrival_list), np.array(start_list)
    return arrival, start, violation


def earliest_transit(distances: np.ndarray, service_time: np.ndarray) -> np.ndarray:
    """Least time from leaving node ``i``'s service to arriving at ``j``, through any nodes.

    ``transit[i, j] = service_i + d_ij`` closed under shortest paths (Floyd-Warshall),
    waiting ignored. No route can reach ``j`` from ``i`` sooner, on any travel-time
    matrix: this is the relaxation reachability is decided on. On a matrix that
    obeys the triangle inequality it is the direct time (kept exactly: a shorter
    path must win by more than the feasibility tolerance).
    """
    direct = np.asarray(service_time, dtype=np.float64)[:, None] + distances
    best = direct.copy()
    np.fill_diagonal(best, 0.0)
    for k in range(best.shape[0]):
        np.minimum(best, best[:, k, None] + best[None, k, :], out=best)
    shorter = best < direct - FEASIBILITY_TOLERANCE
    transit = np.where(shorter, best, direct)
    transit.setflags(write=False)
    return transit


def reachable(
    current: int,
    time: float,
    candidates: np.ndarray,
    transit: np.ndarray,
    windows: np.ndarray,
) -> np.ndarray:
    """Boolean mask: which ``candidates`` some order could still reach in their window.

    ``time`` is the service start at ``current``; ``transit`` is
    :func:`earliest_transit`, so a candidate is dropped only when even the
    fastest path to it (through other nodes, without waiting) arrives late.
    """
    arrival = time + transit[current, candidates]
    return arrival <= windows[candidates, 1] + FEASIBILITY_TOLERANCE


def reachable_after(instance, prefix, candidates: np.ndarray) -> np.ndarray:
    """Boolean mask: which ``candidates`` can still be reached in time right after ``prefix``.

    ``prefix`` is an open single-vehicle route; times follow :func:`walk_times`;
    reachability is the shortest-path relaxation of :func:`reachable`.
    """
    _, start, _ = walk_times(prefix, instance.distances, instance.windows, instance.service_time)
    return reachable(
        prefix[-1], float(start[-1]), candidates, instance.earliest_transit, instance.windows
    )


def validate_window_fields(instance, n: int) -> None:
    """Check the windows and service times of a TW instance (sets normalised values).

    A missing ``service_time`` means none (zeros).
    """
    instance._set("windows", as_array("windows", instance.windows, shape=(n, 2)))
    check_windows("", instance.windows, n)
    service = np.zeros(n) if instance.service_time is None else instance.service_time
    instance._set("service_time", as_array("service_time", service, shape=(n,), minimum=0.0))


def check_windows(name_prefix: str, windows: np.ndarray, n: int) -> None:
    """Raise when a window closes before it opens."""
    from rex.errors import InstanceError

    bad = np.flatnonzero(windows[:, 0] > windows[:, 1])
    if bad.size:
        i = int(bad[0])
        raise InstanceError(
            f"{name_prefix}windows[{i}] = [{windows[i, 0]:.6g}, {windows[i, 1]:.6g}] "
            "opens after it closes (expected open <= close)"
        )


def window_feature_scale(windows: np.ndarray) -> tuple[float, float]:
    """Min and max over all customer window values, clamped at 0 (as the reference code normalises them)."""
    customer = np.clip(windows[1:], 0.0, None)
    low, high = float(customer.min()), float(customer.max())
    return low, (high if high > low else low + 1.0)


def start_times_many(
    routes: np.ndarray, distances: np.ndarray, windows: np.ndarray, service_time: np.ndarray
) -> np.ndarray:
    """Service-start times of ``B`` routes of equal length on ``B`` instances of one size.

    ``routes`` is ``(B, T + 1)``, the arrays are stacked per instance (``(B, n, n)``,
    ``(B, n, 2)``, ``(B, n)``). Returns ``(B, T)``: the start at every position but the
    last (the return, which no feature uses). The walk steps through the positions once,
    each step one numpy operation over all routes, with the float operations of
    :func:`walk_times` in its order, so the values are the same.
    """
    rows = np.arange(routes.shape[0])[:, None]
    legs = distances[rows, routes[:, :-1], routes[:, 1:]]
    opens = windows[rows, routes, 0]
    served = service_time[rows, routes]
    start = np.empty((routes.shape[0], routes.shape[1] - 1))
    start[:, 0] = opens[:, 0]
    for i in range(1, start.shape[1]):
        start[:, i] = np.maximum(start[:, i - 1] + served[:, i - 1] + legs[:, i - 1], opens[:, i])
    return start


def time_features_many(instances: Sequence, routes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Scaled windows ``(B, n, 2)`` and scaled service starts ``(B, T)`` of many routes.

    The node and state columns TSPTW and PCTSPTW share (``e', l'`` and ``τ'``), for
    instances of one size with ``windows``, ``distances`` and ``service_time``.
    """
    windows = np.stack([instance.windows for instance in instances])
    scaled, low, span = window_features_many(windows)
    start = start_times_many(
        routes,
        np.stack([instance.distances for instance in instances]),
        windows,
        np.stack([instance.service_time for instance in instances]),
    )
    return scaled, (start - low) / span


def window_features_many(windows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scaled window features of stacked ``(B, n, 2)`` windows, and each instance's scale.

    Returns ``(scaled, low, span)``: ``scaled`` as every instance's own
    ``(clip(windows, 0) - low) / (high - low)`` with :func:`window_feature_scale`'s
    ``(low, high)``; ``low`` and ``span`` shaped ``(B, 1)`` to scale times the same way.
    """
    clipped = np.clip(windows, 0.0, None)
    low = clipped[:, 1:].min(axis=(1, 2))[:, None]
    high = clipped[:, 1:].max(axis=(1, 2))[:, None]
    span = np.where(high > low, high, low + 1.0) - low
    return (clipped - low[:, :, None]) / span[:, :, None], low, span
