"""TSPTW: visit every customer inside its time window (arrival <= close, waiting allowed)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import InstanceError, check_choice
from rex.problems.base import (
    RouteStates,
    RoutingInstance,
    Violation,
    check_customers,
    euclidean_matrix,
    make_rng,
)
from rex.problems.timing import time_features_many, validate_window_fields, walk_times

DISTRIBUTIONS = ("da_silva", "cappart")


def random_tour_windows(
    rng: np.random.Generator,
    distances: np.ndarray,
    *,
    distribution: str,
    max_window: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Customer windows placed around a random tour, so that tour is always feasible.

    ``da_silva`` (the paper's "large time window" set): with ``D_k`` the
    arrival along the tour, ``e_k ~ U(D_k - W/2, D_k)`` and ``l_k ~ U(D_k, D_k + W/2)``.
    ``cappart``: ``e_k ~ U(e_p + d, e_p + d + 0.1)``, ``l_k ~ U(e_k, e_k + 1)``
    with ``e_p`` the previous node's open time.

    Returns
    -------
    windows : numpy.ndarray
        ``(n, 2)`` windows; the depot row is left at zero for the caller.
    tour : numpy.ndarray
        The random customer order the windows were built around (without depot).
    """
    n = distances.shape[0]
    tour = rng.permutation(np.arange(1, n))
    windows = np.zeros((n, 2))
    check_choice(distribution, DISTRIBUTIONS, "unknown TSPTW distribution", InstanceError)
    if distribution == "da_silva":
        previous, arrival = 0, 0.0
        for node in tour:
            arrival += distances[previous, node]
            windows[node, 0] = rng.uniform(arrival - max_window / 2, arrival)
            windows[node, 1] = rng.uniform(arrival, arrival + max_window / 2)
            previous = node
    elif distribution == "cappart":
        previous, previous_open = 0, 0.0
        for node in tour:
            low = previous_open + distances[previous, node]
            windows[node, 0] = rng.uniform(low, low + 0.1)
            windows[node, 1] = rng.uniform(windows[node, 0], windows[node, 0] + 1.0)
            previous, previous_open = node, windows[node, 0]
    return windows, tour


def depot_close_time(
    windows: np.ndarray, distances: np.ndarray, tour: np.ndarray, floor: float
) -> float:
    """The depot's close time: ``floor`` unless the random tour needs longer.

    The reference fixes it at 100 (TSPTW) or 1000 (PCTSPTW), which a random
    tour through more than about 150 customers overshoots; then the close time
    grows so the feasibility guarantee holds for any N.
    """
    time, previous = 0.0, 0
    for node in tour:
        time = max(time + distances[previous, node], windows[node, 0])
        previous = node
    time += distances[previous, 0]
    return max(floor, float(np.ceil(time)))


@dataclass(frozen=True, eq=False, kw_only=True)
class TSPTWInstance(RoutingInstance):
    """A TSP with time windows.

    Parameters
    ----------
    coords : array_like of shape (n, 2), optional
        Coordinates (Euclidean travel times); or give ``travel_time``.
    travel_time : array_like of shape (n, n), optional
        Travel-time matrix (e.g. seconds), possibly asymmetric.
    windows : array_like of shape (n, 2)
        ``[open, close]`` per node; arrival must be <= close. Opens may be
        negative (the da Silva generator makes some); the depot's open time is
        when the vehicle leaves.
    service_time : array_like of shape (n,), optional
        Time spent at each node before leaving it (zeros by default).
    """

    problem: ClassVar[str] = "tsptw"
    has_windows: ClassVar[bool] = True
    class_names: ClassVar[tuple[str, ...]] = ("route_length", "time_window")
    compared: ClassVar[tuple[str, ...]] = ("tsp",)
    feature_dims: ClassVar[tuple[int, int]] = (4, 1)  # x, y, e', l' / tau'
    node_fields: ClassVar[tuple[str, ...]] = ("windows", "service_time")

    windows: np.ndarray
    service_time: np.ndarray | None = None

    def _validate(self, n: int) -> None:
        validate_window_fields(self, n)

    @classmethod
    def generate(
        cls,
        customers: int,
        seed: int,
        *,
        distribution: str = "da_silva",
        max_window: float = 10.0,
        depot_close: float = 100.0,
        with_tour: bool = False,
    ):
        """Draw an instance of the reference code's distribution, N customers plus the depot.

        The windows are placed around a random tour, which therefore is a
        feasible route; ``with_tour=True`` also returns it as a closed route.
        """
        customers = check_customers(customers)
        rng = make_rng(seed)
        coords = rng.uniform(size=(customers + 1, 2))
        distances = euclidean_matrix(coords)
        windows, tour = random_tour_windows(
            rng, distances, distribution=distribution, max_window=max_window
        )
        windows[0] = (0.0, depot_close_time(windows, distances, tour, depot_close))
        instance = cls(coords=coords, windows=windows)
        if with_tour:
            return instance, (0, *tour.tolist(), 0)
        return instance

    def walk(self, route: Sequence[int]) -> tuple[RouteStates, Violation | None]:
        """Length, arrival and service-start times along ``route``; the first late arrival."""
        base, _ = super().walk(route)
        arrival, start, violation = walk_times(
            base.route, self.distances, self.windows, self.service_time
        )
        return RouteStates(
            route=base.route, length=base.length, arrival=arrival, time=start
        ), violation

    def node_features(self) -> np.ndarray:
        """``[x, y, e', l']`` with windows clamped at 0 and min-max scaled over customers."""
        low, high = self.window_scale
        scaled = (np.clip(self.windows, 0.0, None) - low) / (high - low)
        return np.column_stack([self._coords_for_features(), scaled]).astype(np.float32)

    def state_features(self, route: Sequence[int]) -> np.ndarray:
        """``[τ']`` per edge: service-start time at the edge's tail, scaled like the windows."""
        low, high = self.window_scale
        _, start, _ = walk_times(route, self.distances, self.windows, self.service_time)
        return ((start[:-1] - low) / (high - low)).astype(np.float32)[:, None]

    @classmethod
    def features_of_many(
        cls, instances: Sequence[TSPTWInstance], routes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`node_features` and :meth:`state_features` of many routes, one walk for all.

        One time walk for all routes (:func:`~rex.problems.timing.time_features_many`),
        the same values as the one-route walk.
        """
        if any(instance.coords is None for instance in instances):
            return super().features_of_many(instances, routes)
        windows, times = time_features_many(instances, routes)
        coords = np.stack([instance._coords_for_features() for instance in instances])
        nodes = np.concatenate([coords, windows], axis=2).astype(np.float32)
        return nodes, times.astype(np.float32)[:, :, None]
