"""Every routing problem rex knows, by name."""

from __future__ import annotations

from rex.problems.base import RoutingInstance
from rex.problems.cvrp import CVRPInstance
from rex.problems.pctsp import PCTSPInstance
from rex.problems.pctsptw import PCTSPTWInstance
from rex.problems.tsp import TSPInstance
from rex.problems.tsptw import TSPTWInstance

PROBLEMS: dict[str, type[RoutingInstance]] = {
    cls.problem: cls
    for cls in (TSPInstance, TSPTWInstance, PCTSPInstance, PCTSPTWInstance, CVRPInstance)
}
