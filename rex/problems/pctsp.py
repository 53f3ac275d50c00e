"""PCTSP: visit a subset of customers, trading route length against skipped penalties."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.problems.base import (
    RouteStates,
    RoutingInstance,
    Violation,
    as_array,
    check_customers,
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


@dataclass(frozen=True, eq=False, kw_only=True)
class PCTSPInstance(RoutingInstance):
    """A prize-collecting TSP.

    Parameters
    ----------
    coords : array_like of shape (n, 2)
        Node coordinates (or give ``travel_time``).
    prizes, penalties : array_like of shape (n,)
        Non-negative; the depot's entries are ignored.
    min_prize : float
        Prize the route must collect at least.
    max_length : float, optional
        The reference's length budget. Stored for fidelity, **not enforced**
        (the reference code never enforces it either).
    """

    problem: ClassVar[str] = "pctsp"
    has_prizes: ClassVar[bool] = True
    class_names: ClassVar[tuple[str, ...]] = ("route_length", "prize_penalty")
    compared: ClassVar[tuple[str, ...]] = ("tsp",)
    feature_dims: ClassVar[tuple[int, int]] = (4, 2)  # x, y, prize, penalty / P, B
    visits_all: ClassVar[bool] = False
    node_fields: ClassVar[tuple[str, ...]] = ("prizes", "penalties")

    prizes: np.ndarray
    penalties: np.ndarray
    min_prize: float
    max_length: float | None = None

    def _validate(self, n: int) -> None:
        validate_prize_fields(self, n)
        if self.max_length is not None:
            limit = as_array("max_length", self.max_length, shape=(), minimum=0.0)
            self._set("max_length", float(limit))

    @classmethod
    def generate(cls, customers: int, seed: int, *, penalty_factor: float = 3.0) -> PCTSPInstance:
        """Draw an instance of the reference code's distribution."""
        customers = check_customers(customers)
        rng = make_rng(seed)
        coords = rng.uniform(size=(customers + 1, 2))
        prizes, penalties, min_prize, max_length = draw_prizes(
            rng, customers, penalty_factor=penalty_factor
        )
        return cls(
            coords=coords,
            prizes=prizes,
            penalties=penalties,
            min_prize=min_prize,
            max_length=max_length,
        )

    def walk(self, route: Sequence[int]) -> tuple[RouteStates, Violation | None]:
        """Length, collected prize and remaining penalty along ``route``."""
        base, _ = super().walk(route)
        prize, penalty = prize_states(base.route, self.prizes, self.penalties)
        return RouteStates(route=base.route, length=base.length, prize=prize, penalty=penalty), None

    def _rebuild_subset(self, data):
        # a subset may offer less prize than min_prize: ask for at most what it offers
        return type(self)(**cap_min_prize(data))

    def _objective(self, routes, length, unvisited):
        return prize_objective(length, unvisited, self.prizes, self.penalties, self.min_prize)

    def node_features(self) -> np.ndarray:
        """``[x, y, ρ, β]`` per node, unscaled in the training frame
        (:func:`~rex.problems.prizes.prize_frame`)."""
        return np.column_stack([self._coords_for_features(), *prize_node_columns(self)]).astype(
            np.float32
        )

    def state_features(self, route: Sequence[int]) -> np.ndarray:
        """``[P_t, B_t]`` per edge: prize collected and penalty still open at the edge's tail."""
        states, _ = self.walk(route)
        return prize_state_columns(self, states.prize, states.penalty).astype(np.float32)

    @classmethod
    def features_of_many(
        cls, instances: Sequence[PCTSPInstance], routes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`node_features` and :meth:`state_features` of many routes, prizes summed at once."""
        if any(instance.coords is None for instance in instances):
            return super().features_of_many(instances, routes)
        prize_nodes, prize_steps = prize_features_many(instances, routes)
        coords = np.stack([instance._coords_for_features() for instance in instances])
        nodes = np.concatenate([coords, prize_nodes], axis=2)
        return nodes.astype(np.float32), prize_steps.astype(np.float32)
