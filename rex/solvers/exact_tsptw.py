"""Exact TSPTW with a fixed prefix for small residuals (CP-SAT circuit plus time variables).

The annotator of PCTSPTW compares each edge with a TSPTW over the nodes still
reachable; where few nodes are free this proves the optimum. Times use the
conservative integer rounding of :class:`~rex.problems.scaling.IntegerData`
(travel up, closes down), so a proven-feasible route is feasible in floats.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from rex.errors import NotProvenError, SolveError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, free_nodes, merge_options
from rex.solvers.exact import cp_sat_solver


@dataclass(frozen=True)
class ExactTSPTWOptions:
    """Limits of :class:`ExactTSPTWSolver`.

    Parameters
    ----------
    max_free : int
        Refuse residuals with more free customers (use OR-Tools there).
    time_limit : float
        CP-SAT seconds before a :class:`SolveError`.
    scale : int
        Integer scaling of times and distances.
    """

    max_free: int = 12
    time_limit: float = 60.0
    scale: int = DEFAULT_SCALE


class ExactTSPTWSolver(Solver):
    """Proven-optimal TSPTW completion of a prefix with at most ``max_free`` free customers."""

    name: ClassVar[str] = "exact_tsptw"
    problems: ClassVar[frozenset[str]] = frozenset({"tsptw"})
    proves_infeasibility: ClassVar[bool] = True  # its SolveError is a proof, NotProvenError not

    def __init__(self, options: ExactTSPTWOptions | None = None, **overrides) -> None:
        self.options = merge_options(ExactTSPTWOptions, options, overrides)

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        from ortools.sat.python import cp_model

        free = free_nodes(instance, prefix)
        if free.size > self.options.max_free:
            raise UnsupportedError(
                f"exact TSPTW serves at most {self.options.max_free} free customers, got {free.size}"
            )
        data = IntegerData(instance, self.options.scale)
        start = prefix[-1]
        state = instance.prefix_state(prefix)
        start_time = data.time(float(state.time[-1]))
        nodes = [0, *([start] if start != 0 else []), *free.tolist()]
        windows = data.windows
        model = cp_model.CpModel()
        times = {}
        for node in nodes:
            if node == start:
                times[node] = model.NewConstant(start_time)
            elif node == 0:
                times[node] = model.NewIntVar(0, int(windows[0, 1]), "t_end")
            else:
                low, high = (int(v) for v in windows[node])
                if low > high:
                    raise SolveError(f"customer {node}'s window is empty after integer rounding")
                times[node] = model.NewIntVar(low, high, f"t{node}")
        arcs, terms = [], []
        index = {node: i for i, node in enumerate(nodes)}
        for a in nodes:
            for b in nodes:
                if a == b or (b == start and start != 0) or (a == 0 and start != 0):
                    continue
                literal = model.NewBoolVar(f"x{a}_{b}")
                arcs.append((index[a], index[b], literal))
                terms.append((int(data.cost[a, b]), literal, a, b))
                if b != 0 or start != 0:  # no time link into the start of a cycle
                    model.Add(times[b] >= times[a] + int(data.travel[a, b])).OnlyEnforceIf(literal)
        if start != 0:
            fixed = model.NewBoolVar("prefix")
            model.Add(fixed == 1)
            arcs.append((index[0], index[start], fixed))
        elif len(nodes) > 1:
            # empty prefix: the depot is both start (time 0) and end; link arrivals to the end time
            end = model.NewIntVar(0, int(windows[0, 1]), "t_return")
            for _, literal, a, b in terms:
                if b == 0:
                    model.Add(end >= times[a] + int(data.travel[a, b])).OnlyEnforceIf(literal)
        model.AddCircuit(arcs)
        model.Minimize(sum(c * lit for c, lit, _, _ in terms))
        solver = cp_sat_solver(self.options.time_limit)
        status = solver.Solve(model)
        if status == cp_model.INFEASIBLE:
            raise SolveError(f"no completion of prefix {list(prefix)} meets every window")
        if status != cp_model.OPTIMAL:
            raise NotProvenError(
                f"exact TSPTW not proven within {self.options.time_limit} s "
                f"(status {solver.StatusName(status)})"
            )
        successor = {a: b for _, lit, a, b in terms if solver.BooleanValue(lit)}
        order, node = [], start
        while True:
            node = successor[node]
            if node == 0:
                break
            order.append(node)
        route = (*prefix, *order, 0)
        return RawResult([route], scaled_objective=data.route_cost(route), proven_optimal=True)
