"""The kept nodes: the nodes each step's compared problems are solved on."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rex.errors import UnsupportedError, check_choice
from rex.problems.base import RoutingInstance
from rex.problems.compared import CLASS_NAMES

#: how a CVRP vehicle's kept set treats the other vehicles' customers (:mod:`rex.annotate`)
KEPT_RULES = ("unserved", "reference")


def check_kept_rule(rule: str) -> None:
    """Raise :class:`UnsupportedError` naming ``rule`` unless it is one of :data:`KEPT_RULES`."""
    check_choice(rule, KEPT_RULES, "unknown kept rule", UnsupportedError)


def kept_nodes(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    vehicle: int,
    step: int,
    rule: str = "unserved",
) -> np.ndarray:
    """The nodes the compared problems of ``step`` are solved on (sorted, depot first).

    Always the prefix ``route[:step]``, plus the unvisited nodes that can
    still be served: reachable in time (TSPTW, PCTSPTW), every node (PCTSP),
    fitting the remaining load and, by ``rule``, not served by an earlier
    vehicle (``"unserved"``, rex's CVRP rule) or served by any vehicle but this
    one's prefix (``"reference"``, the reference code's). One-vehicle problems
    are the same under both rules.
    """
    if instance.problem not in CLASS_NAMES:
        raise UnsupportedError(
            f"cannot annotate {instance.problem!r}; annotatable problems: {sorted(CLASS_NAMES)}"
        )
    check_kept_rule(rule)
    prefix = tuple(routes[vehicle][:step])
    if rule == "reference":  # the vehicle as if alone: no earlier vehicle's customers go
        candidates = instance.open_customers([routes[vehicle]], 0, step)
    else:
        candidates = instance.open_customers(routes, vehicle, step)
    return np.array(sorted({0, *prefix, *candidates.tolist()}), dtype=np.int64)
