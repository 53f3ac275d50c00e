"""Integer data for the solvers.

Solvers work on integers: distances and times are multiplied by ``scale``
(1e6 by default) and rounded *in the direction that keeps a solver's answer
feasible in floating point*: travel times up, window closes down, prizes
down, the prize target up. Costs are rounded to nearest, so integer
objectives of two solvers are comparable exactly. The instance's own arrays
are never modified (a given travel-time matrix is copied, not scaled in place).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rex.errors import UnsupportedError
from rex.problems.base import FEASIBILITY_TOLERANCE, RoutingInstance

DEFAULT_SCALE = 1_000_000
# OR-Tools and CP-SAT need sums of costs to stay well inside int64.
_MAX_INTEGER = 2**52


@dataclass(frozen=True, eq=False)
class IntegerData:
    """Scaled integer views of one instance (computed lazily, cached).

    Parameters
    ----------
    instance : RoutingInstance
        The instance to scale.
    scale : int
        Multiplier applied before rounding.
    """

    instance: RoutingInstance
    scale: int = DEFAULT_SCALE

    @cached_property
    def cost(self) -> np.ndarray:
        """Arc costs ``rint(d * scale)`` (travel only, no service time)."""
        cost = np.rint(self.instance.distances * self.scale)
        if cost.max(initial=0) * self.instance.num_nodes > _MAX_INTEGER:
            raise UnsupportedError(
                f"distances up to {self.instance.distances.max():.6g} times scale {self.scale} "
                "overflow the solvers' integers; pass a smaller scale"
            )
        return cost.astype(np.int64)

    @cached_property
    def travel(self) -> np.ndarray:
        """Time transits ``ceil((d_ij + service_i) * scale)``, rounded up to stay feasible."""
        inst = self.instance
        service = getattr(inst, "service_time", None)
        service = np.zeros(inst.num_nodes) if service is None else service
        return np.ceil((inst.distances + service[:, None]) * self.scale).astype(np.int64)

    @cached_property
    def windows(self) -> np.ndarray:
        """Windows relative to the depot's open time: open rounded up, close down, opens >= 0."""
        windows = self.instance.windows
        origin = windows[0, 0]
        low = np.ceil(np.clip(windows[:, 0] - origin, 0.0, None) * self.scale)
        high = np.floor((windows[:, 1] - origin) * self.scale)
        return np.column_stack([low, high]).astype(np.int64)

    def time(self, value: float) -> int:
        """A time (e.g. a prefix's service start) on the windows' integer axis, rounded up."""
        return int(np.ceil((value - self.instance.windows[0, 0]) * self.scale))

    @cached_property
    def prizes(self) -> np.ndarray:
        """Customer prizes rounded down (depot 0)."""
        prizes = np.floor(self.instance.prizes * self.scale).astype(np.int64)
        prizes[0] = 0
        return prizes

    @cached_property
    def penalties(self) -> np.ndarray:
        """Customer penalties rounded to nearest (depot 0)."""
        penalties = np.rint(self.instance.penalties * self.scale).astype(np.int64)
        penalties[0] = 0
        return penalties

    @cached_property
    def min_prize(self) -> int:
        """The prize target rounded up; all prizes when the target is all of them."""
        inst = self.instance
        if inst.min_prize >= inst.prizes[1:].sum() - FEASIBILITY_TOLERANCE:
            return int(self.prizes.sum())
        return min(int(np.ceil(inst.min_prize * self.scale)), int(self.prizes.sum()))

    def prize_still_needed(self, prefix) -> int:
        """Scaled prize the route must still collect after visiting ``prefix``."""
        return max(0, self.min_prize - int(self.prizes[list(prefix)].sum()))

    def objective(self, routes) -> int:
        """Integer objective of a solution: route costs plus penalties of unvisited customers."""
        total = sum(self.route_cost(route) for route in routes)
        if self.instance.has_prizes:
            visited = {int(v) for route in routes for v in route}
            total += int(
                sum(
                    self.penalties[j] for j in range(1, self.instance.num_nodes) if j not in visited
                )
            )
        return int(total)

    def route_cost(self, route) -> int:
        """Integer cost of one route."""
        route = np.asarray(route, dtype=np.int64)
        return int(self.cost[route[:-1], route[1:]].sum())
