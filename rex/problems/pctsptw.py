"""PCTSPTW: prize-collecting TSP whose visited customers must be reached in their windows."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.problems.base import (
    RouteStates,
    RoutingInstance,
    Violation,
    check_customers,
    euclidean_matrix,
    interpolate_table,
    make_rng,
)
from rex.problems.prizes import (
    cap_min_prize,
    draw_prizes,
    prize_features_many,
    prize_node_columns,
    prize_objective,
    prize_state_columns,
    prize_states,
    validate_prize_fields,
)
from rex.problems.timing import time_features_many, validate_window_fields, walk_times
from rex.problems.tsptw import depot_close_time, random_tour_windows

# t_max per size (the reference code: W = c_N * 10 with c = 1, 5, 10), interpolated for other N.
MAX_WINDOW_BY_SIZE = {20: 10.0, 50: 50.0, 100: 100.0}


@dataclass(frozen=True, eq=False, kw_only=True)
class PCTSPTWInstance(RoutingInstance):
    """A prize-collecting TSP with time windows on the customers it visits.

    Parameters
    ----------
    coords, travel_time
        As for :class:`~rex.problems.tsptw.TSPTWInstance`.
    prizes, penalties, min_prize
        As for :class:`~rex.problems.pctsp.PCTSPInstance`.
    windows : array_like of shape (n, 2)
        ``[open, close]``; a visited customer must be reached by its close.
    service_time : array_like of shape (n,), optional
        Time spent at each node (zeros by default).
    """

    problem: ClassVar[str] = "pctsptw"
    has_windows: ClassVar[bool] = True
    has_prizes: ClassVar[bool] = True
    class_names: ClassVar[tuple[str, ...]] = ("route_length", "time_window", "prize_penalty")
    compared: ClassVar[tuple[str, ...]] = ("tsp", "tsptw")
    feature_dims: ClassVar[tuple[int, int]] = (6, 3)  # x, y, prize, penalty, e', l' / P, B, tau'
    visits_all: ClassVar[bool] = False
    node_fields: ClassVar[tuple[str, ...]] = ("prizes", "penalties", "windows", "service_time")

    prizes: np.ndarray
    penalties: np.ndarray
    min_prize: float
    windows: np.ndarray
    service_time: np.ndarray | None = None

    def _validate(self, n: int) -> None:
        validate_prize_fields(self, n)
        validate_window_fields(self, n)

    @classmethod
    def generate(
        cls,
        customers: int,
        seed: int,
        *,
        penalty_factor: float = 3.0,
        max_window: float | None = None,
        depot_close: float = 1000.0,
        with_tour: bool = False,
    ):
        """Draw an instance of the reference code's distribution.

        Windows follow the da Silva rule around a random tour of *all*
        customers, with ``t_max`` 10 / 50 / 100 for N = 20 / 50 / 100; that
        tour is feasible (``with_tour=True`` also returns it).
        """
        customers = check_customers(customers)
        rng = make_rng(seed)
        coords = rng.uniform(size=(customers + 1, 2))
        prizes, penalties, min_prize, _ = draw_prizes(rng, customers, penalty_factor=penalty_factor)
        if max_window is None:
            max_window = interpolate_table(MAX_WINDOW_BY_SIZE, customers)
        distances = euclidean_matrix(coords)
        windows, tour = random_tour_windows(
            rng, distances, distribution="da_silva", max_window=max_window
        )
        windows[0] = (0.0, depot_close_time(windows, distances, tour, depot_close))
        instance = cls(
            coords=coords, prizes=prizes, penalties=penalties, min_prize=min_prize, windows=windows
        )
        if with_tour:
            return instance, (0, *tour.tolist(), 0)
        return instance

    def walk(self, route: Sequence[int]) -> tuple[RouteStates, Violation | None]:
        """Length, times, prize and penalty along ``route``; the first late arrival."""
        base, _ = super().walk(route)
        arrival, start, violation = walk_times(
            base.route, self.distances, self.windows, self.service_time
        )
        prize, penalty = prize_states(base.route, self.prizes, self.penalties)
        states = RouteStates(
            route=base.route,
            length=base.length,
            arrival=arrival,
            time=start,
            prize=prize,
            penalty=penalty,
        )
        return states, violation

    def _rebuild_subset(self, data):
        # a subset may offer less prize than min_prize: ask for at most what it offers
        return type(self)(**cap_min_prize(data))

    def _objective(self, routes, length, unvisited):
        return prize_objective(length, unvisited, self.prizes, self.penalties, self.min_prize)

    def node_features(self) -> np.ndarray:
        """``[x, y, ρ, β, e', l']``: prizes as for PCTSP, windows as for TSPTW."""
        low, high = self.window_scale
        scaled = (np.clip(self.windows, 0.0, None) - low) / (high - low)
        return np.column_stack(
            [self._coords_for_features(), *prize_node_columns(self), scaled]
        ).astype(np.float32)

    def state_features(self, route: Sequence[int]) -> np.ndarray:
        """``[P_t, B_t, τ']`` per edge."""
        low, high = self.window_scale
        states, _ = self.walk(route)
        prizes = prize_state_columns(self, states.prize, states.penalty)
        return np.column_stack([prizes, (states.time[:-1] - low) / (high - low)]).astype(np.float32)

    @classmethod
    def features_of_many(
        cls, instances: Sequence[PCTSPTWInstance], routes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`node_features` and :meth:`state_features` of many routes, one walk for all."""
        if any(instance.coords is None for instance in instances):
            return super().features_of_many(instances, routes)
        prize_nodes, prize_steps = prize_features_many(instances, routes)
        windows, times = time_features_many(instances, routes)
        coords = np.stack([instance._coords_for_features() for instance in instances])
        nodes = np.concatenate([coords, prize_nodes, windows], axis=2)
        states = np.concatenate([prize_steps, times[:, :, None]], axis=2)
        return nodes.astype(np.float32), states.astype(np.float32)
