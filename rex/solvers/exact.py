"""Exact TSP with a fixed prefix: proven-optimal Hamiltonian paths (the paper's Concorde role).

With prefix ``(0, ..., c)`` fixed, the rest is the cheapest path from ``c``
through every free customer back to the depot. Three methods, picked by the
number ``k`` of free customers, all on the same integer costs
(:class:`~rex.problems.scaling.IntegerData`), so their optimal values agree
exactly:

- ``k <= brute_force_max``: every permutation, vectorised;
- ``k <= dp_max``: Held-Karp dynamic programming over subsets, vectorised;
- otherwise: CP-SAT ``AddCircuit`` on the contracted graph (the prefix
  becomes one arc depot -> c), with ``linearization_level = 2`` and one worker
  (docs/solvers.md: N = 20 in about 0.03 s).

Ties are broken deterministically, but callers that need tie-independent
answers should compare optimal *values* (:meth:`ExactSolver.optimal_value`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import NotProvenError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, merge_options

_INF = np.iinfo(np.int64).max // 4


@dataclass(frozen=True)
class ExactOptions:
    """Method thresholds and the CP-SAT limit of :class:`ExactSolver`.

    Parameters
    ----------
    brute_force_max : int
        Largest number of free customers solved by enumeration.
    dp_max : int
        Largest number solved by dynamic programming (memory ``2**k * k``).
    time_limit : float
        CP-SAT seconds before giving up with :class:`SolveError` (never a
        non-proven answer).
    scale : int
        Integer scaling of distances.
    """

    brute_force_max: int = 6
    dp_max: int = 12
    time_limit: float = 120.0
    scale: int = DEFAULT_SCALE

    def __post_init__(self) -> None:
        if not 0 <= self.brute_force_max <= 9:
            raise UnsupportedError(f"brute_force_max must be in 0..9, got {self.brute_force_max!r}")
        if not 0 <= self.dp_max <= 20:
            raise UnsupportedError(
                f"dp_max must be in 0..20 (memory grows as 2**k), got {self.dp_max!r}"
            )
        if not self.time_limit > 0:
            raise UnsupportedError(f"time_limit must be positive seconds, got {self.time_limit!r}")


@dataclass(frozen=True)
class PathResult:
    """An optimal completion: the free customers in visiting order and the path's cost."""

    order: tuple[int, ...]
    cost: int
    method: str


def brute_force_path(cost: np.ndarray, start: int, free: np.ndarray, end: int = 0) -> PathResult:
    """Cheapest ``start -> (all of free) -> end`` path by enumerating every order."""
    if free.size == 0:
        return PathResult((), int(cost[start, end]), "brute_force")
    orders = np.array(list(itertools.permutations(free.tolist())), dtype=np.int64)
    total = cost[start, orders[:, 0]] + cost[orders[:, -1], end]
    total = total + cost[orders[:, :-1], orders[:, 1:]].sum(axis=1)
    best = int(np.argmin(total))
    return PathResult(tuple(orders[best].tolist()), int(total[best]), "brute_force")


def held_karp_table(
    cost: np.ndarray, start: int, free: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Held-Karp over subsets of ``free`` (at least one customer): ``best``, ``parent``.

    ``best[mask, j]`` is the cheapest path from ``start`` that visits exactly the
    free customers in ``mask`` and ends at free customer ``j``; ``parent[mask, j]``
    the customer before ``j`` on it (-1 for the first). Both have shape ``(2**k, k)``.
    """
    k = int(free.size)
    local = cost[np.ix_(free, free)]
    masks = np.arange(1 << k)
    best = np.full((1 << k, k), _INF, dtype=np.int64)
    parent = np.full((1 << k, k), -1, dtype=np.int64)
    best[1 << np.arange(k), np.arange(k)] = cost[start, free]
    popcount = np.array([bin(m).count("1") for m in range(1 << k)])
    for size in range(2, k + 1):
        layer = masks[popcount == size]
        for j in range(k):
            bit = 1 << j
            with_j = layer[(layer & bit) != 0]
            previous = best[with_j ^ bit] + local[:, j][None, :]  # (masks, i) -> arrive at j from i
            choice = np.argmin(previous, axis=1)
            best[with_j, j] = previous[np.arange(with_j.size), choice]
            parent[with_j, j] = choice
    return best, parent


def held_karp_order(parent: np.ndarray, free: np.ndarray, mask: int, last: int) -> tuple[int, ...]:
    """The free customers, in visiting order, of the table's path through ``mask`` ending at
    ``free[last]`` (``last`` -1: the empty path)."""
    order, j = [], last
    while j >= 0:
        order.append(int(free[j]))
        mask, j = mask ^ (1 << j), int(parent[mask, j])
    return tuple(reversed(order))


def held_karp_path(cost: np.ndarray, start: int, free: np.ndarray, end: int = 0) -> PathResult:
    """Cheapest ``start -> (all of free) -> end`` path by dynamic programming over subsets
    (:func:`held_karp_table`)."""
    k = int(free.size)
    if k == 0:
        return PathResult((), int(cost[start, end]), "held_karp")
    best, parent = held_karp_table(cost, start, free)
    full = (1 << k) - 1
    closing = best[full] + cost[free, end]
    last = int(np.argmin(closing))
    return PathResult(held_karp_order(parent, free, full, last), int(closing[last]), "held_karp")


def circuit_arcs(model, cost: np.ndarray, start: int, free: np.ndarray, end: int = 0):
    """The arc literals of a CP-SAT ``AddCircuit`` path ``start -> free -> end``.

    Returns ``(index, arcs, terms)``: node -> circuit index, the ``(i, j, literal)``
    arcs, and ``(cost, literal, a, b)`` per arc. Nothing enters ``start`` or leaves
    ``end`` (when they differ): the caller adds the contracted prefix arc end -> start.
    """
    nodes = [end, *([start] if start != end else []), *free.tolist()]
    index = {node: i for i, node in enumerate(nodes)}
    arcs, terms = [], []
    for a in nodes:
        for b in nodes:
            if a == b or (b == start and start != end) or (a == end and start != end):
                continue  # into start and out of end only via the contracted prefix arc
            literal = model.NewBoolVar(f"x{a}_{b}")
            arcs.append((index[a], index[b], literal))
            terms.append((int(cost[a, b]), literal, a, b))
    return index, arcs, terms


def cp_sat_solver(time_limit: float):
    """A one-worker CP-SAT solver with a time limit that leaves Ctrl-C to Python.

    CP-SAT catches SIGINT by default: Ctrl-C during a solve only ends the search (the
    caller sees a non-optimal status, not an interrupt), and after the solve SIGINT is
    left at the C default, so a later Ctrl-C kills the process without Python's cleanup
    (a shard's ``.tmp``, a training run's "rerun to resume").
    """
    from ortools.sat.python import cp_model

    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.catch_sigint_signal = False
    return solver


def solve_circuit(model, time_limit: float):
    """Solve ``model`` with this module's CP-SAT settings (one worker, linearization 2):
    ``(solver, status)``."""
    solver = cp_sat_solver(time_limit)
    solver.parameters.linearization_level = 2
    return solver, solver.Solve(model)


def circuit_order(solver, terms, start: int, end: int = 0) -> tuple[int, ...]:
    """The nodes a solved circuit visits after ``start`` and before ``end``."""
    successor = {a: b for _, lit, a, b in terms if solver.BooleanValue(lit)}
    order, node = [], start
    while node in successor and successor[node] != end:
        node = successor[node]
        order.append(node)
    return tuple(order)


def cp_sat_path(
    cost: np.ndarray, start: int, free: np.ndarray, end: int = 0, *, time_limit: float = 120.0
) -> PathResult:
    """Cheapest path by CP-SAT ``AddCircuit``; the prefix is contracted into the arc end -> start."""
    from ortools.sat.python import cp_model

    model = cp_model.CpModel()
    index, arcs, terms = circuit_arcs(model, cost, start, free, end)
    if start != end:
        fixed = model.NewBoolVar("prefix")
        model.Add(fixed == 1)
        arcs.append((index[end], index[start], fixed))
    model.AddCircuit(arcs)
    model.Minimize(sum(c * lit for c, lit, _, _ in terms))
    solver, status = solve_circuit(model, time_limit)
    if status != cp_model.OPTIMAL:
        raise NotProvenError(
            f"exact solver did not prove optimality within {time_limit} s "
            f"(CP-SAT status {solver.StatusName(status)}, {len(free)} free customers)"
        )
    order = circuit_order(solver, terms, start, end)
    return PathResult(order, round(solver.ObjectiveValue()), "cp_sat")


class ExactSolver(Solver):
    """Proven-optimal TSP completion of a prefix (symmetric or asymmetric costs).

    Parameters
    ----------
    options : ExactOptions, optional
        Thresholds and limits; keyword arguments override single fields.

    Examples
    --------
    >>> from rex.problems import TSPInstance
    >>> inst = TSPInstance.generate(8, seed=0)
    >>> solver = ExactSolver()
    >>> solver.solve(inst).scaled_objective == solver.optimal_value(inst)
    True
    """

    name: ClassVar[str] = "exact"
    problems: ClassVar[frozenset[str]] = frozenset({"tsp"})
    proves_infeasibility: ClassVar[bool] = True  # its SolveError is a proof, NotProvenError not

    def __init__(self, options: ExactOptions | None = None, **overrides) -> None:
        self.options = merge_options(ExactOptions, options, overrides)

    def optimal_path(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> PathResult:
        """The optimal completion of a validated, open prefix, by the method its size calls for."""
        return self.path_on(IntegerData(instance, self.options.scale).cost, prefix)

    def path_on(self, cost: np.ndarray, prefix: tuple[int, ...]) -> PathResult:
        """The optimal completion of ``prefix`` on the integer cost matrix ``cost``."""
        used = set(prefix)
        free = np.array([j for j in range(1, cost.shape[0]) if j not in used], dtype=np.int64)
        start = prefix[-1]
        if free.size <= self.options.brute_force_max:
            return brute_force_path(cost, start, free)
        if free.size <= self.options.dp_max:
            return held_karp_path(cost, start, free)
        return cp_sat_path(cost, start, free, time_limit=self.options.time_limit)

    def optimal_value(self, instance: RoutingInstance, prefix=(0,)) -> int:
        """The optimal tour cost (integer scale, prefix included) over tours that start with ``prefix``."""
        return self.solve(instance, prefix).scaled_objective

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        path = self.optimal_path(instance, prefix)
        route = (*prefix, *path.order, 0)
        data = IntegerData(instance, self.options.scale)
        return RawResult([route], scaled_objective=data.route_cost(route), proven_optimal=True)
