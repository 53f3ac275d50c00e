"""Exact prize-collecting TSP with a fixed prefix (the reference code's PCTSPTW compared problem).

The reference code labels a PCTSPTW edge by a PCTSP over the nodes still
reachable in time (windows removed) once the TSP disagrees; the exact
annotator needs that optimum proven. With prefix ``(0, ..., c)`` fixed, the
rest is a path from ``c`` through a *chosen* subset ``S`` of the free
customers back to the depot, minimising its length plus the penalties of the
free customers left out, with the prizes of the prefix and ``S`` reaching the
minimum prize. Two methods, on the same integer data as every other solver
(:class:`~rex.problems.scaling.IntegerData`: prizes rounded down, the target
up, so a proven route is feasible in floats):

- ``k <= dp_max`` free customers: Held-Karp over subsets, whose table holds
  the cheapest path through *every* subset, so the best subset is one more
  vectorised minimum over the masks that collect enough prize;
- otherwise: CP-SAT ``AddCircuit`` with a self-loop per free customer (taking
  it means skipping the customer and paying its penalty), the prefix
  contracted into the arc depot -> c.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import NotProvenError, SolveError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, free_nodes, merge_options
from rex.solvers.exact import (
    PathResult,
    circuit_arcs,
    circuit_order,
    held_karp_order,
    held_karp_table,
    solve_circuit,
)

_INF = np.iinfo(np.int64).max // 4


@dataclass(frozen=True)
class ExactPCTSPOptions:
    """Method threshold and CP-SAT limit of :class:`ExactPCTSPSolver`.

    Parameters
    ----------
    dp_max : int
        Largest number of free customers solved by dynamic programming (memory ``2**k * k``).
    time_limit : float
        CP-SAT seconds before a :class:`SolveError` (never a non-proven answer).
    scale : int
        Integer scaling of distances, prizes and penalties.
    """

    dp_max: int = 12
    time_limit: float = 120.0
    scale: int = DEFAULT_SCALE

    def __post_init__(self) -> None:
        if not 0 <= self.dp_max <= 18:
            raise UnsupportedError(
                f"dp_max must be in 0..18 (memory grows as 2**k), got {self.dp_max!r}"
            )
        if not self.time_limit > 0:
            raise UnsupportedError(f"time_limit must be positive seconds, got {self.time_limit!r}")


def subset_prizes(values: np.ndarray) -> np.ndarray:
    """``out[mask]`` = sum of ``values[j]`` over the bits ``j`` of ``mask`` (all ``2**k`` masks)."""
    out = np.zeros(1 << values.size, dtype=np.int64)
    for j, value in enumerate(values.tolist()):
        out[1 << j : 1 << (j + 1)] = out[: 1 << j] + value  # masks with top bit j
    return out


def held_karp_prize_path(
    cost: np.ndarray,
    start: int,
    free: np.ndarray,
    prizes: np.ndarray,
    penalties: np.ndarray,
    need: int,
    end: int = 0,
) -> PathResult:
    """Cheapest ``start -> (a subset of free) -> end`` path plus the penalties left out.

    :func:`~rex.solvers.exact.held_karp_table` holds the cheapest path through every
    subset of the free customers; a subset qualifies when its prizes reach ``need``.
    Raises :class:`SolveError` when no subset does.
    """
    k = int(free.size)
    collected = subset_prizes(prizes[free])
    left_out = int(penalties[free].sum()) - subset_prizes(penalties[free])
    value = np.full(1 << k, _INF, dtype=np.int64)
    value[0] = int(cost[start, end]) + left_out[0]
    last_of = np.full(1 << k, -1, dtype=np.int64)
    if k:
        best, parent = held_karp_table(cost, start, free)
        closing = best + cost[free, end][None, :]
        last_of[1:] = np.argmin(closing[1:], axis=1)
        value[1:] = closing[np.arange(1, 1 << k), last_of[1:]] + left_out[1:]
    value[collected < need] = _INF
    chosen = int(np.argmin(value))
    total = int(value[chosen])
    if total >= _INF:
        raise SolveError(
            f"no subset of the {k} free customers collects the prize still needed ({need})"
        )
    if not chosen:
        return PathResult((), total, "held_karp")
    return PathResult(
        held_karp_order(parent, free, chosen, int(last_of[chosen])), total, "held_karp"
    )


def prize_circuit_model(
    cost: np.ndarray,
    start: int,
    free: np.ndarray,
    prizes: np.ndarray,
    penalties: np.ndarray,
    need: int,
    end: int = 0,
):
    """The CP-SAT model of :func:`cp_sat_prize_path`: ``(model, terms, loops)``, the
    ``(cost, literal, a, b)`` arc terms and every self-loop literal by node (a free
    customer's: skipped, its penalty paid; with an empty prefix the depot's: the tour stays
    home), for a caller that hints a known tour."""
    from ortools.sat.python import cp_model

    closed = start == end  # an empty prefix: the tour may also stay at the depot
    model = cp_model.CpModel()
    index, arcs, terms = circuit_arcs(model, cost, start, free, end)
    skipped = {}
    for node in free.tolist():
        skipped[node] = model.NewBoolVar(f"skip{node}")
        arcs.append((index[node], index[node], skipped[node]))
    loops = dict(skipped)
    if closed:  # staying home skips everyone (else the customers could circle without it)
        stay = loops[end] = model.NewBoolVar("stay")
        arcs.append((index[end], index[end], stay))
        for skip in skipped.values():
            model.AddImplication(stay, skip)
    else:
        fixed = model.NewBoolVar("prefix")
        model.Add(fixed == 1)
        arcs.append((index[end], index[start], fixed))
    model.AddCircuit(arcs)
    model.Add(sum(int(prizes[v]) * (1 - s) for v, s in skipped.items()) >= need)
    model.Minimize(
        sum(c * lit for c, lit, _, _ in terms)
        + sum(int(penalties[v]) * s for v, s in skipped.items())
    )
    return model, terms, loops


def cp_sat_prize_path(
    cost: np.ndarray,
    start: int,
    free: np.ndarray,
    prizes: np.ndarray,
    penalties: np.ndarray,
    need: int,
    end: int = 0,
    *,
    time_limit: float = 120.0,
) -> PathResult:
    """The same optimum as :func:`held_karp_prize_path`, by CP-SAT with optional nodes."""
    from ortools.sat.python import cp_model

    model, terms, _ = prize_circuit_model(cost, start, free, prizes, penalties, need, end)
    solver, status = solve_circuit(model, time_limit)
    if status == cp_model.INFEASIBLE:
        raise SolveError(
            f"no subset of the {free.size} free customers collects the prize still needed ({need})"
        )
    if status != cp_model.OPTIMAL:
        raise NotProvenError(
            f"exact PCTSP solver did not prove optimality within {time_limit} s "
            f"(CP-SAT status {solver.StatusName(status)}, {free.size} free customers)"
        )
    order = circuit_order(solver, terms, start, end)
    return PathResult(order, round(solver.ObjectiveValue()), "cp_sat")


class ExactPCTSPSolver(Solver):
    """Proven-optimal PCTSP completion of a prefix (any distances, minimum prize exact).

    Parameters
    ----------
    options : ExactPCTSPOptions, optional
        Threshold and limit; keyword arguments override single fields.

    Examples
    --------
    >>> from rex.problems import PCTSPInstance
    >>> inst = PCTSPInstance.generate(8, seed=0)
    >>> solution = ExactPCTSPSolver().solve(inst)
    >>> solution.proven_optimal and inst.evaluate(solution.routes).feasible
    True
    """

    name: ClassVar[str] = "exact_pctsp"
    problems: ClassVar[frozenset[str]] = frozenset({"pctsp"})
    proves_infeasibility: ClassVar[bool] = True  # its SolveError is a proof, NotProvenError not

    def __init__(self, options: ExactPCTSPOptions | None = None, **overrides) -> None:
        self.options = merge_options(ExactPCTSPOptions, options, overrides)

    def optimal_path(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> PathResult:
        """The optimal completion of a validated, open prefix (its ``cost`` has the penalties)."""
        data = IntegerData(instance, self.options.scale)
        free = free_nodes(instance, prefix)
        args = (data.cost, prefix[-1], free, data.prizes, data.penalties)
        need = data.prize_still_needed(prefix)
        if free.size <= self.options.dp_max:
            return held_karp_prize_path(*args, need)
        return cp_sat_prize_path(*args, need, time_limit=self.options.time_limit)

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        path = self.optimal_path(instance, prefix)
        route = (*prefix, *path.order, 0)
        data = IntegerData(instance, self.options.scale)
        return RawResult([route], scaled_objective=data.objective([route]), proven_optimal=True)
