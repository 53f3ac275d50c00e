"""TSP: visit every customer once and return; the relaxation the annotator compares against."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.problems.base import RoutingInstance, check_customers, make_rng


@dataclass(frozen=True, eq=False, kw_only=True)
class TSPInstance(RoutingInstance):
    """A travelling-salesman instance: coordinates or a (possibly asymmetric) matrix.

    Examples
    --------
    >>> inst = TSPInstance.generate(customers=5, seed=0)
    >>> inst.num_nodes
    6
    """

    problem: ClassVar[str] = "tsp"

    @classmethod
    def generate(cls, customers: int, seed: int) -> TSPInstance:
        """Uniform coordinates in the unit square, ``customers + 1`` nodes."""
        customers = check_customers(customers)
        rng = make_rng(seed)
        return cls(coords=rng.uniform(size=(customers + 1, 2)))

    def node_features(self) -> np.ndarray:
        """``[x, y]`` per node."""
        return self._coords_for_features().astype(np.float32)

    def state_features(self, route) -> np.ndarray:
        """TSP has no global state: shape ``(T, 0)``."""
        return np.zeros((len(route) - 1, 0), dtype=np.float32)
