"""The routing problems: instances, generators, evaluation and classifier features.

Use :func:`get_problem` to look a problem up by name, :func:`generate` to draw
an instance of the reference distributions.
"""

from __future__ import annotations

from rex.errors import InstanceError, check_choice
from rex.problems.base import (
    Evaluation,
    Route,
    Routes,
    RouteStates,
    RoutingInstance,
    Violation,
    join_routes,
    parse_route_text,
    split_flat_route,
)
from rex.problems.compared import CLASS_NAMES, COMPARED, PCTSPTW_COMPARED
from rex.problems.cvrp import CVRPInstance
from rex.problems.pctsp import PCTSPInstance
from rex.problems.pctsptw import PCTSPTWInstance
from rex.problems.registry import PROBLEMS
from rex.problems.tsp import TSPInstance
from rex.problems.tsptw import TSPTWInstance


def get_problem(name: str) -> type[RoutingInstance]:
    """The instance class of problem ``name`` (``tsp``, ``tsptw``, ``pctsp``, ``pctsptw``, ``cvrp``)."""
    key = str(name).lower()
    if key not in PROBLEMS:
        check_choice(name, sorted(PROBLEMS), "unknown problem", InstanceError)
    return PROBLEMS[key]


def generate(problem: str, customers: int, seed: int, **options) -> RoutingInstance:
    """Draw instance ``seed`` of ``problem`` with ``customers`` customers (plus the depot)."""
    return get_problem(problem).generate(customers, seed, **options)


def instance_from_dict(data: dict) -> RoutingInstance:
    """Rebuild any instance from :meth:`RoutingInstance.to_dict` output."""
    if "problem" not in data:
        raise InstanceError(f"instance data has no 'problem' key (keys: {sorted(data)})")
    problem = data["problem"]
    return get_problem(str(problem)).from_dict(data)


__all__ = [
    "CLASS_NAMES",
    "COMPARED",
    "PCTSPTW_COMPARED",
    "PROBLEMS",
    "CVRPInstance",
    "Evaluation",
    "PCTSPInstance",
    "PCTSPTWInstance",
    "Route",
    "RouteStates",
    "Routes",
    "RoutingInstance",
    "TSPInstance",
    "TSPTWInstance",
    "Violation",
    "generate",
    "get_problem",
    "instance_from_dict",
    "join_routes",
    "parse_route_text",
    "split_flat_route",
]
