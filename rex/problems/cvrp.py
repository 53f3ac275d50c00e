"""CVRP: several vehicles of one capacity serve every customer's demand."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import InstanceError
from rex.problems.base import (
    RouteStates,
    RoutingInstance,
    Violation,
    as_array,
    check_customers,
    interpolate_table,
    make_rng,
)

# Capacities of Nazari et al. / Kool et al., which the reference code uses. The paper's text says 20 for N = 20, the code (and the
# class ratios the paper reports, computed with it) use 30: we follow the
# code and the literature; pass ``capacity=20`` for the paper's text.
CAPACITY_BY_SIZE = {10: 20.0, 20: 30.0, 50: 40.0, 100: 50.0}


@dataclass(frozen=True, eq=False, kw_only=True)
class CVRPInstance(RoutingInstance):
    """A capacitated vehicle-routing instance (unlimited identical vehicles).

    Parameters
    ----------
    coords : array_like of shape (n, 2)
        Node coordinates (or give ``travel_time``).
    demands : array_like of int, shape (n,)
        Non-negative integer demands; the depot's must be 0.
    capacity : int
        Vehicle capacity, at least the largest demand.
    """

    problem: ClassVar[str] = "cvrp"
    has_capacity: ClassVar[bool] = True
    class_names: ClassVar[tuple[str, ...]] = ("route_length", "capacity")
    compared: ClassVar[tuple[str, ...]] = ("tsp",)
    feature_dims: ClassVar[tuple[int, int]] = (3, 1)  # x, y, q/Q / R
    multi_vehicle: ClassVar[bool] = True
    node_fields: ClassVar[tuple[str, ...]] = ("demands",)

    demands: np.ndarray
    capacity: int

    def _validate(self, n: int) -> None:
        self._set(
            "demands", as_array("demands", self.demands, shape=(n,), dtype=np.int64, minimum=0)
        )
        if self.demands[0] != 0:
            raise InstanceError(f"the depot's demand must be 0, got {int(self.demands[0])}")
        capacity = as_array("capacity", self.capacity, shape=(), dtype=np.int64, minimum=1)
        if int(capacity) < int(self.demands.max()):
            worst = int(np.argmax(self.demands))
            raise InstanceError(
                f"capacity {int(capacity)} is below the demand {int(self.demands[worst])} "
                f"of customer {worst} (expected capacity >= max demand)"
            )
        self._set("capacity", int(capacity))

    @classmethod
    def generate(cls, customers: int, seed: int, *, capacity: int | None = None) -> CVRPInstance:
        """Uniform coordinates, demands uniform on {1..9}, capacity by size, as the reference code draws them."""
        customers = check_customers(customers)
        rng = make_rng(seed)
        coords = rng.uniform(size=(customers + 1, 2))
        demands = rng.integers(1, 10, size=customers + 1)
        demands[0] = 0
        if capacity is None:
            capacity = round(interpolate_table(CAPACITY_BY_SIZE, customers))
        return cls(coords=coords, demands=demands, capacity=capacity)

    @property
    def min_vehicles(self) -> int:
        """Lower bound on the number of vehicles: ``ceil(total demand / capacity)``."""
        return int(-(-int(self.demands.sum()) // self.capacity))

    def walk(self, route: Sequence[int]) -> tuple[RouteStates, Violation | None]:
        """Length and remaining capacity along one vehicle route; the first overload."""
        base, _ = super().walk(route)
        remaining = self.capacity - np.cumsum(self.demands[list(base.route)])
        violation = None
        over = np.flatnonzero(remaining < 0)
        if over.size:
            i = int(over[0])
            violation = Violation(
                "capacity",
                f"load {self.capacity - int(remaining[i])} exceeds capacity {self.capacity} "
                f"at node {base.route[i]}",
                position=i,
                node=int(base.route[i]),
            )
        states = RouteStates(
            route=base.route, length=base.length, remaining_capacity=remaining.astype(np.float64)
        )
        return states, violation

    def node_features(self) -> np.ndarray:
        """``[x, y, q / Q]`` per node."""
        return np.column_stack([self._coords_for_features(), self.demands / self.capacity]).astype(
            np.float32
        )

    def state_features(self, route: Sequence[int]) -> np.ndarray:
        """``[R_t]`` per edge: remaining capacity share after serving the edge's tail."""
        states, _ = self.walk(route)
        return (states.remaining_capacity[:-1] / self.capacity).astype(np.float32)[:, None]
