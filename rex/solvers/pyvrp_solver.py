"""PyVRP adapter: TSPTW, CVRP, PCTSP and PCTSPTW by iterated local search, prefixes as residuals.

A prefix is never modelled node by node: the vehicle starts at a depot placed
on the prefix's last node, at the prefix's time (TSPTW) or with the capacity
the prefix left (CVRP); earlier CVRP vehicles keep their routes and their
customers leave the model. Everything runs on the same integer data as the
other solvers (:class:`~rex.problems.scaling.IntegerData`): costs rounded to
nearest, travel times (service included) rounded up, closes rounded down, so
a route PyVRP finds feasible is feasible in floating point too.

Two facts of PyVRP shape this module (docs/solvers.md):

- its penalty bounds assume loads on the scale of distances: demands 1..9
  against distances x1e6 gave infeasible or worse CVRP routes, so demands
  and capacity are multiplied by ``load_scale`` (exact: a common factor);
- an unused vehicle costs nothing, while the open vehicle of a CVRP prefix
  must still return to the depot. It is therefore forced to serve a dummy
  client first, which only its own routing profile reaches for free.

PyVRP has optional clients with prizes but no minimum-prize constraint. The
prize-collecting problems are therefore modelled exactly with a second
vehicle, the *skip vehicle*: every customer is a required client; the skip
vehicle's own profile charges the penalty of each customer it enters
(``cost[i, j] = penalty_j``) and nothing for travel or time; its capacity in
a prize load dimension is the prize the route may leave behind (all prizes
minus the target). Whatever the skip vehicle serves is what the route skips,
so the objective is route length plus skipped penalties and the capacity is
the minimum-prize constraint. The route vehicle must still return home when
it skips everything, so it is anchored by a dummy client as above.

Runs are deterministic: a fixed seed and an iteration limit, never a clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import SolveError, UnsupportedError
from rex.problems.base import RoutingInstance, prefix_segments
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, free_nodes, merge_options


@dataclass(frozen=True)
class PyVrpOptions:
    """Search limits of :class:`PyVrpSolver`.

    Parameters
    ----------
    iterations : int
        Iterated-local-search iterations (``pyvrp.stop.MaxIterations``).
    hinted_iterations : int or None
        Iterations when :meth:`~rex.solvers.base.Solver.solve` is given a
        ``hint`` (a TSPTW route to start from; None: ``iterations``).
    seed : int
        PyVRP's random seed; with ``iterations`` it makes runs repeatable.
    restarts : int
        Independent searches from seeds ``seed``, ``seed + 1``, ... (each of
        ``iterations``); the cheapest feasible answer wins, the first on a tie.
        PyVRP's prize-collecting answers at N = 50 depend on the seed far more
        than on the iterations, so several short searches beat one long one
        (``bench/pctsptw_audit.py --only pctsp``); 1: one search, the answers made
        before the option existed.
    patience : int or None
        Also stop a search after this many iterations without a better solution
        (``pyvrp.stop.NoImprovement``, beside ``iterations``; None: run every
        iteration). Iteration counts, not seconds, so a search stays repeatable.
    neighbours : int or None
        Size of the granular neighbourhood each local-search move looks at
        (``pyvrp.search.NeighbourhoodParams.num_neighbours``; None: PyVRP's
        default of 50, every other client at N = 50). A smaller one makes each
        iteration cheaper; ``bench/dataset_cost.py`` measures the gap it costs.
    load_scale : int or None
        Common factor for demands and capacity (keeps loads on the scale of
        the integer distances, which PyVRP's penalties assume). None: the
        power of ten nearest to median arc cost / mean demand (1e5 for
        rex's unit-square instances).
    vehicles : int or None
        CVRP fleet size (default: one vehicle per customer, so never binding).
    scale : int
        Integer scaling of distances and times.
    """

    iterations: int = 1000
    #: iterations of a search started from a hint route (None: ``iterations``); TSPTW only
    hinted_iterations: int | None = None
    seed: int = 1234
    restarts: int = 1
    patience: int | None = None
    neighbours: int | None = None
    load_scale: int | None = None
    vehicles: int | None = None
    scale: int = DEFAULT_SCALE

    def __post_init__(self) -> None:
        for name in (
            "iterations",
            "restarts",
            "load_scale",
            "hinted_iterations",
            "neighbours",
            "patience",
        ):
            value = getattr(self, name)
            if name not in ("iterations", "restarts") and value is None:
                continue
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise UnsupportedError(f"pyvrp {name} must be a positive integer, got {value!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise UnsupportedError(f"pyvrp seed must be a non-negative integer, got {self.seed!r}")
        if self.vehicles is not None and (not isinstance(self.vehicles, int) or self.vehicles < 1):
            raise UnsupportedError(
                f"pyvrp vehicles must be a positive integer or null, got {self.vehicles!r}"
            )


@dataclass
class _Residual:
    """The problem PyVRP sees: which original node each location is, and who starts where."""

    nodes: list[int]  # location -> original node; location 0 is the depot
    clients: list[int]  # locations that are clients
    start_location: int  # where the (open) vehicle starts
    start_time: int = 0
    open_capacity: int | None = None  # CVRP: capacity left to the open vehicle
    heads: tuple[tuple[int, ...], ...] = ()  # CVRP: closed prefix routes, kept as they are
    open_head: tuple[int, ...] = (0,)
    prize_target: int | None = None  # prize problems: prize still to collect after the prefix


class PyVrpSolver(Solver):
    """PyVRP for TSPTW, CVRP, PCTSP and PCTSPTW with a prefix solved as a residual problem.

    Parameters
    ----------
    options : PyVrpOptions, optional
        Search limits; keyword arguments override single fields.
    """

    name: ClassVar[str] = "pyvrp"
    problems: ClassVar[frozenset[str]] = frozenset({"tsptw", "cvrp", "pctsp", "pctsptw"})

    def __init__(self, options: PyVrpOptions | None = None, **overrides) -> None:
        self.options = merge_options(PyVrpOptions, options, overrides)

    #: TSPTW searches start from a hint route: the annotator's next compared solve differs
    #: from its last one by one fixed node, so its last route is nearly the answer
    uses_hints: ClassVar[bool] = True

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        return self._solve_hinted(instance, prefix, None)

    def _solve_hinted(
        self, instance: RoutingInstance, prefix: tuple[int, ...], hint: tuple[int, ...] | None
    ) -> RawResult:
        data = IntegerData(instance, self.options.scale)
        residual = self._residual(instance, prefix, data)
        if instance.has_prizes or instance.multi_vehicle:
            hint = None  # the skip-vehicle and fleet models start from their own solutions
        routes = self._run(instance, data, residual, hint)
        return RawResult(routes, scaled_objective=data.objective(routes))

    # ---- the residual problem

    def _residual(
        self, instance: RoutingInstance, prefix: tuple[int, ...], data: IntegerData
    ) -> _Residual:
        free = free_nodes(instance, prefix).tolist()
        if not instance.multi_vehicle:
            current = prefix[-1]
            state = instance.prefix_state(prefix)
            nodes = [0, *([current] if current != 0 else []), *free]
            return _Residual(
                nodes=nodes,
                clients=list(range(len(nodes) - len(free), len(nodes))),
                start_location=1 if current != 0 else 0,
                start_time=data.time(float(state.time[-1])) if instance.has_windows else 0,
                open_head=prefix,
                prize_target=data.prize_still_needed(prefix) if instance.has_prizes else None,
            )
        segments = prefix_segments(prefix)
        last = segments[-1]
        is_open = len(last) > 1 and last[-1] != 0
        heads = tuple(s for s in segments if len(s) > 1 and not (is_open and s is last))
        nodes = [0, *([last[-1]] if is_open else []), *free]
        left = instance.capacity - int(instance.demands[list(last)].sum()) if is_open else None
        return _Residual(
            nodes=nodes,
            clients=list(range(len(nodes) - len(free), len(nodes))),
            start_location=1 if is_open else 0,
            open_capacity=left,
            heads=heads,
            open_head=last if is_open else (0,),
        )

    # ---- solving

    def _run(
        self,
        instance: RoutingInstance,
        data: IntegerData,
        res: _Residual,
        hint: tuple[int, ...] | None = None,
    ):
        import pyvrp

        if instance.has_prizes:
            problem, dummy = self._prize_problem_data(instance, data, res)
        else:
            problem, dummy = self._problem_data(instance, data, res)
        iterations, start = self.options.iterations, None
        if hint is not None:
            start = pyvrp.Solution(problem, [_hint_visits(res, hint)])
            iterations = self.options.hinted_iterations or iterations
        result = self._best_search(problem, iterations, start)
        if not result.is_feasible():
            raise SolveError(
                f"PyVRP found no feasible completion of prefix {list(res.open_head)} "
                f"in {iterations} iterations (seed {self.options.seed}"
                + (f", {self.options.restarts} restarts" if self.options.restarts > 1 else "")
                + ")"
            )
        client_location = {i: loc for i, loc in enumerate(res.clients)}
        if dummy is not None:
            client_location[len(res.clients)] = None
        routes = []
        for route in result.best.routes():
            if instance.has_prizes and route.vehicle_type() == 1:
                continue  # the skip vehicle: the customers the route leaves out
            visits = [client_location[a.idx] for a in route if a.is_client()]
            visits = [res.nodes[loc] for loc in visits if loc is not None]
            routes.append((route.vehicle_type(), visits))
        return self._assemble(instance, res, routes)

    def _best_search(self, problem, iterations: int, start):
        """The cheapest feasible result of ``restarts`` searches (the first on a tie; the
        first search's result when none is feasible)."""
        import pyvrp
        from pyvrp.stop import MaxIterations, MultipleCriteria, NoImprovement

        best = None
        for restart in range(self.options.restarts):
            # a fresh criterion per search: NoImprovement counts from its own start
            stop = MaxIterations(iterations)
            if self.options.patience is not None:
                stop = MultipleCriteria([stop, NoImprovement(self.options.patience)])
            result = pyvrp.solve(
                problem,
                stop=stop,
                seed=self.options.seed + restart,
                collect_stats=False,
                display=False,
                initial_solution=start,
                **self._params(),
            )
            if best is None or (
                result.is_feasible() and (not best.is_feasible() or result.cost() < best.cost())
            ):
                best = result
        return best

    def _params(self) -> dict:
        """``pyvrp.solve``'s ``params`` where an option differs from PyVRP's defaults (none by
        default, so routes made before the option existed stay the same)."""
        if self.options.neighbours is None:
            return {}
        from pyvrp import SolveParams
        from pyvrp.search import NeighbourhoodParams

        return {
            "params": SolveParams(
                neighbourhood=NeighbourhoodParams(num_neighbours=self.options.neighbours)
            )
        }

    def _problem_data(self, instance: RoutingInstance, data: IntegerData, res: _Residual):
        import pyvrp

        o = self.options
        nodes = np.asarray(res.nodes, dtype=np.int64)
        cost = data.cost[np.ix_(nodes, nodes)]
        duration = None
        if instance.has_windows:
            duration = data.travel[np.ix_(nodes, nodes)].copy()  # service of i is in row i
            np.fill_diagonal(duration, 0)  # PyVRP requires it; a node never follows itself
        coords = (
            instance.coords[nodes] if instance.coords is not None else np.zeros((len(nodes), 2))
        )
        locations = [pyvrp.Location(float(x), float(y)) for x, y in coords]
        depots = [pyvrp.Depot(0)]
        if res.start_location != 0:
            depots.append(pyvrp.Depot(res.start_location))
        start_depot = len(depots) - 1
        clients, vehicle_types = [], []
        dummy = None
        if instance.has_windows:
            windows = data.windows[nodes]
            close = int(windows[0, 1])
            for loc in res.clients:
                clients.append(
                    pyvrp.Client(loc, tw_early=int(windows[loc, 0]), tw_late=int(windows[loc, 1]))
                )
            vehicle_types.append(
                pyvrp.VehicleType(
                    1,
                    start_depot=start_depot,
                    end_depot=0,
                    tw_early=res.start_time,
                    tw_late=close,
                )
            )
            return (
                pyvrp.ProblemData(locations, clients, depots, vehicle_types, [cost], [duration]),
                None,
            )
        # CVRP
        scale = o.load_scale or _load_scale(cost, instance.demands)
        demands = instance.demands[nodes].astype(np.int64) * scale
        for loc in res.clients:
            clients.append(pyvrp.Client(loc, delivery=[int(demands[loc])]))
        fleet = o.vehicles or max(1, len(res.clients))
        zero = np.zeros_like(cost)
        if res.start_location == 0:
            vehicle_types.append(pyvrp.VehicleType(fleet, capacity=[instance.capacity * scale]))
            problem = pyvrp.ProblemData(locations, clients, depots, vehicle_types, [cost], [zero])
            return problem, None
        # the open vehicle must still go home: a dummy client at its start, free only to it
        big = int(cost.max(initial=0)) * (len(nodes) + 2) + 1
        locations.append(locations[res.start_location])
        d = len(locations) - 1
        shared = _with_anchor(cost, big)
        own = _with_anchor(cost, big, res.start_location)
        dummy = pyvrp.Client(d, delivery=[0])
        clients.append(dummy)
        vehicle_types.append(
            pyvrp.VehicleType(
                1,
                capacity=[res.open_capacity * scale],
                start_depot=start_depot,
                end_depot=0,
                profile=1,
            )
        )
        vehicle_types.append(
            pyvrp.VehicleType(fleet, capacity=[instance.capacity * scale], profile=0)
        )
        zeros = np.zeros_like(shared)
        problem = pyvrp.ProblemData(
            locations, clients, depots, vehicle_types, [shared, own], [zeros, zeros]
        )
        return problem, dummy

    def _prize_problem_data(self, instance: RoutingInstance, data: IntegerData, res: _Residual):
        """The exact prize-collecting model: a route vehicle and a skip vehicle (module doc)."""
        import pyvrp

        nodes = np.asarray(res.nodes, dtype=np.int64)
        n = len(nodes)
        cost = data.cost[np.ix_(nodes, nodes)]
        travel = np.zeros_like(cost)
        if instance.has_windows:
            travel = data.travel[np.ix_(nodes, nodes)].copy()
            np.fill_diagonal(travel, 0)
        prizes = data.prizes[nodes]
        free_prize = int(prizes[res.clients].sum())
        may_skip = free_prize - int(res.prize_target or 0)
        if may_skip < 0:
            raise SolveError(
                f"prefix {list(res.open_head)} cannot reach the minimum prize: the customers "
                f"left offer {free_prize} of the {res.prize_target} still needed (scaled)"
            )
        # location n: the dummy client anchoring the route vehicle (at its start), see module doc
        big = int(cost.max(initial=0)) * (n + 2) + int(data.penalties.sum()) + 1
        start = res.start_location
        route_cost = _with_anchor(cost, big, start)
        route_time = np.pad(travel, ((0, 1), (0, 1)))
        route_time[n, :n] = travel[start]
        route_time[:, n] = 0
        skip_cost = np.zeros_like(route_cost)
        skip_cost[:, res.clients] = data.penalties[nodes[res.clients]][None, :]
        skip_cost[:, n] = big  # the anchor belongs to the route vehicle
        np.fill_diagonal(skip_cost, 0)
        skip_time = np.zeros_like(route_cost)

        coords = instance.coords[nodes] if instance.coords is not None else np.zeros((n, 2))
        locations = [pyvrp.Location(float(x), float(y)) for x, y in coords]
        locations.append(locations[start])
        depots = [pyvrp.Depot(0)] + ([pyvrp.Depot(start)] if start else [])
        if instance.has_windows:
            windows = data.windows[nodes]
            close, opens = int(windows[0, 1]), windows[:, 0]
        else:
            close, opens = None, np.zeros(n, dtype=np.int64)
        window = (
            (lambda loc: {"tw_early": int(windows[loc, 0]), "tw_late": int(windows[loc, 1])})
            if instance.has_windows
            else (lambda loc: {})
        )
        clients = [
            pyvrp.Client(loc, delivery=[int(prizes[loc])], **window(loc)) for loc in res.clients
        ]
        anchor_window = {"tw_early": res.start_time, "tw_late": close} if close is not None else {}
        clients.append(pyvrp.Client(n, delivery=[0], **anchor_window))
        limits = {"tw_early": res.start_time, "tw_late": close} if close is not None else {}
        skip_limits = {"tw_early": 0, "tw_late": max(close, int(opens.max()))} if close else {}
        vehicle_types = [
            pyvrp.VehicleType(
                1,
                capacity=[free_prize],
                start_depot=len(depots) - 1,
                end_depot=0,
                profile=0,
                **limits,
            ),
            pyvrp.VehicleType(1, capacity=[may_skip], profile=1, **skip_limits),
        ]
        problem = pyvrp.ProblemData(
            locations,
            clients,
            depots,
            vehicle_types,
            [route_cost, skip_cost],
            [route_time, skip_time],
        )
        return problem, clients[-1]

    @staticmethod
    def _assemble(instance: RoutingInstance, res: _Residual, routes):
        """Original-id routes: kept prefix routes, the continued open route, the rest."""
        if not instance.multi_vehicle:
            if len(routes) != 1:
                raise SolveError(f"PyVRP returned {len(routes)} routes for one vehicle")
            return [(*res.open_head, *routes[0][1], 0)]
        first = [
            (*res.open_head, *visits, 0) for vt, visits in routes if vt == 0 and res.start_location
        ]
        if res.start_location and not first:
            first = [(*res.open_head, 0)]
        others = [(0, *visits, 0) for vt, visits in routes if not (vt == 0 and res.start_location)]
        return [*res.heads, *first, *[r for r in others if len(r) > 2]]


def _with_anchor(cost: np.ndarray, big: int, start: int | None = None) -> np.ndarray:
    """``cost`` with one more location, the anchor (a dummy client), as its last row/column.

    Entering the anchor costs ``big``, except from ``start`` when given (the profile of
    the vehicle it anchors, which then leaves it as it would leave ``start``).
    """
    anchored = np.pad(cost, ((0, 1), (0, 1)))
    anchored[-1, :] = big
    anchored[:, -1] = big
    anchored[-1, -1] = 0
    if start is not None:
        anchored[start, -1] = 0
        anchored[-1, :-1] = cost[start]
    return anchored


def _load_scale(cost: np.ndarray, demands: np.ndarray) -> int:
    """Power of ten that puts loads on the scale of arc costs (exact: a common factor)."""
    arcs = cost[~np.eye(cost.shape[0], dtype=bool)]
    typical = float(np.median(arcs)) if arcs.size else 1.0
    load = float(np.mean(demands[1:])) if demands.size > 1 and demands[1:].any() else 1.0
    return int(10 ** max(0, round(np.log10(max(typical / max(load, 1.0), 1.0)))))


def _hint_visits(res: _Residual, hint: tuple[int, ...]) -> list[int]:
    """The residual's clients (PyVRP client indices) in the order ``hint`` visits them.

    Clients the hint does not visit follow in their own order, so any route
    (even one of another prefix) gives a complete starting solution.
    """
    index = {res.nodes[loc]: i for i, loc in enumerate(res.clients)}
    order = list(dict.fromkeys(index[v] for v in hint if v in index))
    placed = set(order)
    return order + [i for i in range(len(res.clients)) if i not in placed]
