"""OR-Tools routing adapter for every problem, with the prefix locked or solved as a residual.

Two ways to honour a prefix, which must agree on quality:

- ``locks`` (default): the whole instance is modelled and the prefix chain is
  locked onto the first vehicle(s) (``ApplyLocksToAllVehicles``), as the
  paper's code does;
- ``residual``: only the rest is modelled: the vehicle starts at the prefix's
  last node, at the prefix's time, with the prefix's collected prize and
  remaining capacity, and the prefix's customers are gone.

A problem that must visit every node is modelled without disjunctions, so a
node can never be dropped silently. When the first-solution heuristic finds
nothing (it happens on tight TSPTW windows), the adapter retries with
disjunctions of a prohibitive penalty, so the search can start from a partial
route, and fails with :class:`~rex.errors.SolveError` if a node is still
dropped at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2

from rex.errors import SolveError, UnsupportedError, check_choice
from rex.problems.base import RoutingInstance, join_routes, prefix_segments, split_flat_route
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, free_nodes, merge_options

FIRST_SOLUTION_STRATEGIES = tuple(
    name for name in routing_enums_pb2.FirstSolutionStrategy.Value.keys() if name not in ("UNSET",)
)
METAHEURISTICS = tuple(
    name
    for name in routing_enums_pb2.LocalSearchMetaheuristic.Value.keys()
    if name not in ("UNSET",)
)
PREFIX_MODES = ("locks", "residual")
_FALLBACK = "LOCAL_CHEAPEST_INSERTION"


@dataclass(frozen=True)
class OrToolsOptions:
    """Search settings of the OR-Tools adapter.

    Parameters
    ----------
    first_solution_strategy : str
        A ``FirstSolutionStrategy`` name; the paper used ``PATH_CHEAPEST_ARC``.
    metaheuristic : str
        A ``LocalSearchMetaheuristic`` name; the paper used ``GUIDED_LOCAL_SEARCH``.
    time_limit : float or None
        Seconds per solve (the paper: 5). Wall-clock limits make results
        depend on machine load; datasets should bound by ``solution_limit``.
    solution_limit : int or None
        Stop after this many improving solutions (deterministic).
    prefix_mode : {"locks", "residual"}
        How the prefix is imposed (module docstring).
    vehicles : int or None
        CVRP fleet size; by default enough for a first-fit packing of the
        remaining demand, ``ceil(2 * demand / capacity) + 1``.
    scale : int
        Integer scaling of distances, times and prizes.
    backstop_seconds : float
        Time limit used when ``time_limit`` is None, so that a search which
        no solution limit ends (no first solution found) still stops.
    """

    first_solution_strategy: str = "PATH_CHEAPEST_ARC"
    metaheuristic: str = "GUIDED_LOCAL_SEARCH"
    time_limit: float | None = 5.0
    solution_limit: int | None = None
    prefix_mode: str = "locks"
    vehicles: int | None = None
    scale: int = DEFAULT_SCALE
    backstop_seconds: float = 20.0

    def __post_init__(self) -> None:
        check_choice(
            self.first_solution_strategy,
            FIRST_SOLUTION_STRATEGIES,
            "unknown first_solution_strategy",
            UnsupportedError,
        )
        check_choice(self.metaheuristic, METAHEURISTICS, "unknown metaheuristic", UnsupportedError)
        check_choice(self.prefix_mode, PREFIX_MODES, "unknown prefix_mode", UnsupportedError)
        if self.time_limit is not None and not self.time_limit > 0:
            raise UnsupportedError(
                f"time_limit must be positive seconds or None, got {self.time_limit!r}"
            )
        if self.solution_limit is not None and (
            not isinstance(self.solution_limit, int) or self.solution_limit < 1
        ):
            raise UnsupportedError(
                f"solution_limit must be a positive integer or None, got {self.solution_limit!r}"
            )
        if (
            self.time_limit is None
            and self.solution_limit is None
            and self.metaheuristic not in ("GREEDY_DESCENT", "AUTOMATIC")
        ):
            raise UnsupportedError(
                f"{self.metaheuristic} never stops on its own: set time_limit or solution_limit"
            )
        if self.vehicles is not None and (not isinstance(self.vehicles, int) or self.vehicles < 1):
            raise UnsupportedError(
                f"vehicles must be a positive integer or None, got {self.vehicles!r}"
            )

    def search_parameters(self):
        """The ``RoutingSearchParameters`` these options stand for."""
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = getattr(
            routing_enums_pb2.FirstSolutionStrategy, self.first_solution_strategy
        )
        params.local_search_metaheuristic = getattr(
            routing_enums_pb2.LocalSearchMetaheuristic, self.metaheuristic
        )
        # Without a time limit a backstop still ends a search that never completes
        # (first-solution heuristics can backtrack without end); a search that a
        # solution limit ends first never meets it, so results stay deterministic.
        seconds = self.time_limit if self.time_limit is not None else self.backstop_seconds
        params.time_limit.FromMilliseconds(max(1, round(seconds * 1000)))
        if self.solution_limit is not None:
            params.solution_limit = self.solution_limit
        return params


@dataclass
class _Model:
    """What is handed to the routing model: local nodes and per-vehicle start state."""

    nodes: np.ndarray  # local id -> original id; local 0 is the depot
    starts: list[int]
    ends: list[int]
    locks: list[list[int]]  # local ids locked after each vehicle's start
    closed: list[bool]  # the locked chain is the vehicle's whole route
    start_times: list[int] | None = None  # fixed service start at each vehicle's start
    capacities: list[int] | None = None
    start_demand_free: set[int] = field(default_factory=set)  # local starts already served
    prize_target: int | None = None
    heads: list[tuple[int, ...]] = field(
        default_factory=list
    )  # original-id routes kept as they are
    open_head: tuple[int, ...] = ()  # original-id prefix the first vehicle continues


class OrToolsSolver(Solver):
    """OR-Tools routing for TSP, TSPTW, PCTSP, PCTSPTW and CVRP.

    Parameters
    ----------
    options : OrToolsOptions, optional
        Search settings; keyword arguments override single fields.

    Examples
    --------
    >>> from rex.problems import TSPTWInstance
    >>> inst = TSPTWInstance.generate(10, seed=1)
    >>> sol = OrToolsSolver(time_limit=None, solution_limit=50).solve(inst, prefix=(0,))
    >>> sol.route[0], sol.route[-1]
    (0, 0)
    """

    name: ClassVar[str] = "ortools"
    problems: ClassVar[frozenset[str]] = frozenset({"tsp", "tsptw", "pctsp", "pctsptw", "cvrp"})
    visits_most: ClassVar[bool] = True

    @classmethod
    def deterministic(cls, solutions: int = 100, **overrides) -> OrToolsSolver:
        """The preset rex uses wherever answers must repeat: no clock, ``solutions`` limit
        (``overrides`` may still set any option, a clock included)."""
        return cls(**{"time_limit": None, "solution_limit": solutions, **overrides})

    def __init__(self, options: OrToolsOptions | None = None, **overrides) -> None:
        self.options = merge_options(OrToolsOptions, options, overrides)

    # ---- model specs

    def _vehicles_for(self, instance: RoutingInstance, free: np.ndarray, fixed: int) -> int:
        if self.options.vehicles is not None:
            if self.options.vehicles < fixed:
                raise UnsupportedError(
                    f"vehicles={self.options.vehicles} is fewer than the {fixed} vehicle routes in the prefix"
                )
            return self.options.vehicles
        demand = int(instance.demands[free].sum())
        extra = -(-2 * demand // instance.capacity) + 1
        return fixed + min(extra, max(int(free.size), 1))

    def _locks_model(
        self, instance: RoutingInstance, prefix: tuple[int, ...], data: IntegerData
    ) -> _Model:
        nodes = np.arange(instance.num_nodes)
        if not instance.multi_vehicle:
            return _Model(
                nodes=nodes,
                starts=[0],
                ends=[0],
                locks=[list(prefix[1:])],
                closed=[False],
                start_times=[0] if instance.has_windows else None,
                prize_target=data.min_prize if instance.has_prizes else None,
            )
        segments = prefix_segments(prefix)
        locks = [[v for v in seg if v != 0] for seg in segments]
        closed = [seg[-1] == 0 and len(seg) > 1 for seg in segments]
        vehicles = self._vehicles_for(instance, free_nodes(instance, prefix), len(segments))
        locks += [[] for _ in range(vehicles - len(locks))]
        closed += [False] * (vehicles - len(closed))
        return _Model(
            nodes=nodes,
            starts=[0] * vehicles,
            ends=[0] * vehicles,
            locks=locks,
            closed=closed,
            capacities=[instance.capacity] * vehicles,
        )

    def _residual_model(
        self, instance: RoutingInstance, prefix: tuple[int, ...], data: IntegerData
    ) -> _Model:
        free = free_nodes(instance, prefix)
        if not instance.multi_vehicle:
            current = prefix[-1]
            nodes = np.array([0, current, *free.tolist()]) if current != 0 else np.array([0, *free])
            start = 1 if current != 0 else 0
            state = instance.prefix_state(prefix)
            model = _Model(
                nodes=nodes,
                starts=[start],
                ends=[0],
                locks=[[]],
                closed=[False],
                open_head=prefix,
            )
            if instance.has_windows:
                model.start_times = [data.time(float(state.time[-1]))]
            if instance.has_prizes:
                model.prize_target = data.prize_still_needed(prefix)
            return model
        segments = prefix_segments(prefix)
        open_segment = segments[-1] if segments[-1][-1] != 0 or len(segments[-1]) == 1 else None
        heads = [seg for seg in segments if seg is not open_segment and len(seg) > 1]
        has_open = open_segment is not None and len(open_segment) > 1
        current = open_segment[-1] if has_open else None
        nodes = np.array([0, *([current] if has_open else []), *free.tolist()])
        vehicles = self._vehicles_for(instance, free, len(heads) + int(has_open)) - len(heads)
        starts = [1 if has_open else 0] + [0] * (vehicles - 1)
        capacities = [instance.capacity] * vehicles
        if has_open:
            capacities[0] = int(instance.capacity - instance.demands[list(open_segment)].sum())
        return _Model(
            nodes=nodes,
            starts=starts,
            ends=[0] * vehicles,
            locks=[[] for _ in range(vehicles)],
            closed=[False] * vehicles,
            capacities=capacities,
            start_demand_free={1} if has_open else set(),
            heads=heads,
            open_head=open_segment if has_open else (0,),
        )

    # ---- solving

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        data = IntegerData(instance, self.options.scale)
        if self.options.prefix_mode == "residual" and len(prefix) > 1:
            model = self._residual_model(instance, prefix, data)
        else:
            model = self._locks_model(instance, prefix, data)
        # With windows, first-solution heuristics often find no complete route and,
        # without a time limit, search for one forever: start soft right away.
        soft_first = instance.visits_all and instance.has_windows
        # Problems that must visit every node run "soft" (disjunctions of a prohibitive
        # penalty) when the first try finds nothing, or at once with windows. A
        # solution limit counts partial routes too, so a search can end with nodes
        # still out (or short of the prize): then retry from an insertion heuristic,
        # which starts with nearly every node in (docs/solvers.md), and with 10x the limit.
        soft = instance.visits_all
        limit = self.options.solution_limit
        attempts = [
            {"soft": soft_first},
            {"soft": soft},
            {"soft": soft, "strategy": _FALLBACK},
            {"soft": soft, "strategy": _FALLBACK, "solution_limit": limit * 10 if limit else None},
        ]
        if soft_first or not soft:
            attempts.pop(1)  # the second try would repeat the first
        routes = None
        for attempt in attempts:
            routes = self._run(instance, data, model, **attempt)
            if routes is not None:
                break
        if routes is None:
            raise SolveError(
                f"OR-Tools found no feasible completion of prefix {list(prefix)} "
                f"({self.options.first_solution_strategy} + {self.options.metaheuristic}, "
                f"time_limit={self.options.time_limit}, solution_limit={self.options.solution_limit})"
            )
        return RawResult(routes, scaled_objective=data.objective(routes))

    def solve_visiting_most(
        self, instance: RoutingInstance, prefix=(0,)
    ) -> tuple[tuple[tuple[int, ...], ...], tuple[int, ...]]:
        """Best effort for problems that must visit every node: visit as many as possible.

        Every customer gets a penalty larger than any route, so the search
        first maximises the number of visited customers, then minimises length.

        Returns
        -------
        routes : tuple of routes
            Honours the prefix and every other constraint on the visited nodes.
        skipped : tuple of int
            The customers left out.
        """
        prefix = instance.check_prefix(prefix)
        data = IntegerData(instance, self.options.scale)
        if self.options.prefix_mode == "residual" and len(prefix) > 1:
            model = self._residual_model(instance, prefix, data)
        else:
            model = self._locks_model(instance, prefix, data)
        routes = None
        # insertion first: path-building heuristics can search without end when a
        # locked prefix leaves windows that no extension meets
        for strategy in (_FALLBACK, None):
            routes = self._run(
                instance, data, model, soft=True, strategy=strategy, allow_drops=True
            )
            if routes is not None:
                break
        if routes is None:
            raise SolveError(f"OR-Tools found no route at all after prefix {list(prefix)}")
        routes = tuple(tuple(int(v) for v in r) for r in routes)
        for v, route in enumerate(routes):
            _, violation = instance.walk(route)
            if violation is not None:
                raise SolveError(f"best-effort route {v} is infeasible: {violation.message}")
        if join_routes(routes)[: len(prefix)] != prefix:
            raise SolveError(f"best-effort route does not start with the prefix {list(prefix)}")
        visited = {v for r in routes for v in r}
        return routes, tuple(j for j in range(1, instance.num_nodes) if j not in visited)

    def _run(
        self,
        instance,
        data: IntegerData,
        model: _Model,
        *,
        soft: bool,
        strategy: str | None = None,
        solution_limit: int | None = None,
        allow_drops: bool = False,
    ):
        """One OR-Tools search over ``model``: the routes, or None when it found none usable."""
        routing, manager = self._routing_model(data, model)
        self._add_constraints(routing, manager, instance, data, model, soft=soft)
        params = self.options.search_parameters()
        if strategy is not None:
            params.first_solution_strategy = getattr(
                routing_enums_pb2.FirstSolutionStrategy, strategy
            )
        if solution_limit is not None:
            params.solution_limit = solution_limit
        routing.CloseModelWithParameters(params)
        self._apply_locks(routing, manager, model)
        assignment = routing.SolveWithParameters(params)
        if assignment is None:
            return None
        routes = self._read_routes(routing, manager, assignment, model)
        return self._accepted(instance, data, model, routes, allow_drops=allow_drops)

    # ---- the stages of a search

    @staticmethod
    def _routing_model(data: IntegerData, model: _Model):
        """Index manager and routing model with the arc costs of ``model``'s nodes."""
        nodes = model.nodes
        manager = pywrapcp.RoutingIndexManager(
            len(nodes), len(model.starts), model.starts, model.ends
        )
        routing = pywrapcp.RoutingModel(manager)
        cost = routing.RegisterTransitMatrix(data.cost[np.ix_(nodes, nodes)].tolist())
        routing.SetArcCostEvaluatorOfAllVehicles(cost)
        if model.starts[0] != 0:
            # the open vehicle of a residual prefix must still drive home: OR-Tools would
            # otherwise count its "empty" route (start -> end) as free (docs/solvers.md)
            routing.SetVehicleUsedWhenEmpty(True, 0)
        return routing, manager

    def _add_constraints(self, routing, manager, instance, data, model: _Model, *, soft: bool):
        """Windows, prizes, capacities, and (soft) a prohibitive penalty per dropped customer."""
        nodes, is_start = model.nodes, set(model.starts)

        def customer_indices():
            for i in range(1, len(nodes)):
                if i not in is_start:
                    yield i, manager.NodeToIndex(i)

        if instance.has_windows:
            self._add_time(routing, manager, data, model, customer_indices())
        if instance.has_prizes:
            self._add_prizes(routing, manager, data, model, customer_indices())
        if model.capacities is not None:
            demands = instance.demands[nodes].astype(np.int64)
            for i in model.start_demand_free:
                demands[i] = 0
            demand = routing.RegisterUnaryTransitVector(demands.tolist())
            routing.AddDimensionWithVehicleCapacity(demand, 0, model.capacities, True, "load")
        if soft:
            big = int(data.cost.max(initial=1)) * len(nodes) * 100 + 1
            for _, index in customer_indices():
                routing.AddDisjunction([index], big)

    @staticmethod
    def _apply_locks(routing, manager, model: _Model) -> None:
        """Fix the prefix (locks mode); closed prefix routes end where they end."""
        nodes = model.nodes
        locks = [
            [manager.NodeToIndex(int(np.flatnonzero(nodes == v)[0])) for v in lock]
            for lock in model.locks
        ]
        if not any(locks):
            return
        if not routing.ApplyLocksToAllVehicles(locks, False):
            raise SolveError(f"OR-Tools rejected the prefix locks {model.locks}")
        for v, (lock, closed) in enumerate(zip(locks, model.closed, strict=True)):
            if closed and lock:
                routing.solver().Add(routing.NextVar(lock[-1]) == routing.End(v))

    @staticmethod
    def _read_routes(routing, manager, assignment, model: _Model) -> list[list[int]]:
        """Every vehicle's route of the assignment, in original node ids."""
        routes = []
        for v in range(len(model.starts)):
            index, route = routing.Start(v), []
            while True:
                route.append(int(model.nodes[manager.IndexToNode(index)]))
                if routing.IsEnd(index):
                    break
                index = assignment.Value(routing.NextVar(index))
            routes.append(route)
        return routes

    @staticmethod
    def _accepted(instance, data, model: _Model, routes, *, allow_drops: bool):
        """The assembled routes, or None when the soft model still drops or misses the prize."""
        if (
            not allow_drops
            and instance.visits_all
            and sum(len(r) - 2 for r in routes) + _head_count(model) < instance.customers
        ):
            return None  # the soft model still drops a node: no complete route was found
        routes = _assemble(instance, model, routes)
        if instance.has_prizes:
            visited = sorted({v for r in routes for v in r})
            if int(data.prizes[visited].sum()) < data.min_prize:
                return None  # the soft prize target is still missed
        return routes

    @staticmethod
    def _add_time(routing, manager, data: IntegerData, model: _Model, customers) -> None:
        windows = data.windows
        horizon = int(windows[0, 1])
        start_times = model.start_times or [0] * len(model.starts)
        capacity = max(horizon, *start_times)
        transit = routing.RegisterTransitMatrix(
            data.travel[np.ix_(model.nodes, model.nodes)].tolist()
        )
        routing.AddDimension(transit, capacity, capacity, False, "time")
        time = routing.GetDimensionOrDie("time")
        for i, index in customers:
            low, high = windows[model.nodes[i]]
            time.CumulVar(index).SetRange(int(low), int(high))
        for v, start_time in enumerate(start_times):
            time.CumulVar(routing.Start(v)).SetValue(int(start_time))
            time.CumulVar(routing.End(v)).SetMax(horizon)

    @staticmethod
    def _add_prizes(routing, manager, data: IntegerData, model: _Model, customers) -> None:
        prizes = data.prizes[model.nodes].copy()
        for start in model.starts:
            prizes[start] = 0  # the start node's prize is already in the prefix
        total = int(prizes.sum())
        prize = routing.RegisterUnaryTransitVector(prizes.tolist())
        routing.AddDimension(prize, 0, max(total, 1), True, "prize")
        # Soft target: a hard one leaves first-solution heuristics without any start
        # (they fail at once, or search without end). A unit of missing prize costs
        # more than any route, and a route still short of it is rejected afterwards.
        shortfall_cost = int(data.cost.max(initial=1)) * len(model.nodes) + 1
        routing.GetDimensionOrDie("prize").SetCumulVarSoftLowerBound(
            routing.End(0), int(model.prize_target or 0), shortfall_cost
        )
        # cumul costs are skipped for an unused vehicle: an empty route must pay them too
        routing.SetVehicleUsedWhenEmpty(True, 0)
        for i, index in customers:
            routing.AddDisjunction([index], int(data.penalties[model.nodes[i]]))


def _head_count(model: _Model) -> int:
    """Customers served by prefix routes that were not modelled (residual mode)."""
    heads = sum(len(h) - 2 for h in model.heads)
    if model.open_head and model.starts and model.starts[0] != 0:
        heads += len(model.open_head) - 1  # the open head's customers (its last is the start)
    return heads


def _assemble(instance: RoutingInstance, model: _Model, routes: list[list[int]]):
    """Original-id routes: fixed heads first, then the modelled vehicles, empty ones dropped."""
    if model.starts[0] != 0:  # residual: the first vehicle continues the open head
        routes[0] = [*model.open_head, *routes[0][1:]]
    full = [list(h) for h in model.heads] + [r for r in routes if len(r) > 2]
    if not instance.multi_vehicle:
        return [full[0] if full else [0, 0]]
    return list(split_flat_route([0, *[v for r in full for v in r[1:]]])) if full else [[0, 0]]
