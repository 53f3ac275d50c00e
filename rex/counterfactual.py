"""Why-not questions and their counterfactual routes.

"Why did vehicle ``v`` go from ``B`` to ``C`` at step ``t``, and not to ``D``?"
is a :class:`WhyNotQuestion`. Its counterfactual route keeps the actual
prefix ``route[:t]``, takes the edge ``B -> D`` and solves the rest of the
*same* problem (the paper's Algorithm 2). After a detour some customers may
no longer be reachable in time: the counterfactual then visits as many as it
can and lists the ones it had to skip (the paper's feasibility ratio counts
them) instead of failing.

CVRP rule: the vehicles before ``v`` keep their routes; vehicle ``v`` keeps
its prefix and takes ``D``; vehicle ``v`` and the later vehicles are then
re-planned over the customers not yet served, because taking ``D`` can move
a customer from one of them to ``v`` (and ``v``'s freed capacity can move
others back).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rex.errors import RouteError, SolveError
from rex.problems.base import Evaluation, Routes, RoutingInstance, join_routes
from rex.problems.timing import reachable_after
from rex.solvers import OrToolsSolver, Solution, Solver


class QuestionError(RouteError):
    """A why-not question that does not fit the route; says which rule it breaks."""


@dataclass(frozen=True)
class WhyNotQuestion:
    """ "Why ``actual`` at step ``step`` of vehicle ``vehicle``, and not ``alternative``?"

    Attributes
    ----------
    vehicle : int
        Index of the vehicle route (0 for single-vehicle problems).
    step : int
        1-based step: the edge ``route[step - 1] -> route[step]``.
    alternative : int
        The node the counterfactual edge goes to instead of ``route[step]``.
    """

    vehicle: int
    step: int
    alternative: int


@dataclass(frozen=True)
class CounterfactualRoute:
    """The answer to a why-not question.

    Attributes
    ----------
    question : WhyNotQuestion
        The question answered.
    actual_edge, counterfactual_edge : tuple of int
        ``(route[step-1], route[step])`` and ``(route[step-1], alternative)``.
    routes : tuple of routes
        The counterfactual solution.
    prefix : tuple of int
        The fixed flat prefix it was solved from (ends with the alternative).
    skipped : tuple of int
        Customers that must be visited but no order could still reach.
    evaluation : Evaluation
        Evaluation of ``routes`` on the instance (``coverage`` names ``skipped``).
    solver : str
        Solver that completed it.
    """

    question: WhyNotQuestion
    actual_edge: tuple[int, int]
    counterfactual_edge: tuple[int, int]
    routes: Routes
    prefix: tuple[int, ...]
    skipped: tuple[int, ...]
    evaluation: Evaluation
    solver: str

    @property
    def feasibility_ratio(self) -> float:
        """Share of the customers the route had to visit that it still visits (1.0 = all)."""
        required = len(self.skipped) + len({v for r in self.routes for v in r if v != 0})
        return 1.0 - len(self.skipped) / required if required else 1.0


def alternatives(
    instance: RoutingInstance, routes: Sequence[Sequence[int]], vehicle: int, step: int
) -> list[int]:
    """Nodes the vehicle could have gone to at ``step`` instead of the actual one.

    Not yet visited (by this vehicle's prefix or, for CVRP, by an earlier
    vehicle), reachable in time (TSPTW, PCTSPTW), fitting the remaining
    capacity (CVRP). The depot is an alternative where a route may end early
    (PCTSP, PCTSPTW, CVRP) and the actual edge does not already return.
    """
    route = tuple(routes[vehicle])
    candidates = instance.open_customers(routes, vehicle, step)
    options = [int(j) for j in candidates if j != route[step]]
    if _may_return(instance, route, step):
        options.insert(0, 0)
    return options


def _may_return(instance: RoutingInstance, route: tuple[int, ...], step: int) -> bool:
    """Whether going back to the depot at ``step`` is a real alternative."""
    if route[step] == 0 or step == 1:
        return False  # the actual edge returns already, or the route would be empty
    if instance.multi_vehicle:
        return True
    if instance.visits_all:
        return False
    collected = float(instance.prizes[list(route[1:step])].sum())
    return collected >= instance.min_prize - 1e-9


def check_question(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    question: WhyNotQuestion,
    names: Sequence[str] | None = None,
    clock: Callable[[float], str] | None = None,
) -> Routes:
    """Validate ``question`` against the solution; returns the routes as tuples.

    Parameters
    ----------
    instance, routes, question
        The solution and the question about it.
    names, clock
        Stop names and a clock formatter: with them, a refusal speaks of stops and
        clock times ("Kyoto Geishinkan is visited earlier in the route"), as a tour's
        user knows them, instead of node ids and steps.

    Raises
    ------
    QuestionError
        Naming the rule the question breaks.
    """
    routes = instance.check_routes(routes)
    q = question
    if not 0 <= q.vehicle < len(routes):
        raise QuestionError(
            f"vehicle {q.vehicle} does not exist; the solution has vehicles 0..{len(routes) - 1}"
        )
    route = routes[q.vehicle]
    if not 1 <= q.step < len(route):
        raise QuestionError(
            f"step {q.step} does not exist; vehicle {q.vehicle}'s route has steps 1..{len(route) - 1}"
        )
    node = q.alternative
    if not 0 <= node < instance.num_nodes:
        raise QuestionError(
            f"node {node} does not exist; the instance has nodes 0..{instance.num_nodes - 1}"
        )
    named = names is not None
    stop = (lambda v: names[v]) if named else (lambda v: f"node {v}")
    when = clock or (lambda t: f"{t:.6g}")
    after = f"after {stop(route[q.step - 1])}" if named else f"at step {q.step}"
    if node == route[q.step]:
        raise QuestionError(
            f"{stop(node)} is where the route goes {after}; ask about another stop"
            if named
            else f"node {node} is the actual next node at step {q.step}; ask about another node"
        )
    allowed = alternatives(instance, routes, q.vehicle, q.step)
    if node in allowed:
        return routes
    prefix = route[: q.step]
    if node == 0:
        raise QuestionError(
            f"the route cannot return to {stop(0)} {after}: every destination comes first"
            if named
            else f"the depot is no alternative at step {q.step}: {instance.problem} must visit "
            "every customer first"
        )
    if node in prefix:
        raise QuestionError(
            f"{stop(node)} is visited earlier in the route; {after} it can only go to a stop "
            "not yet visited"
            if named
            else f"node {node} is already visited before step {q.step}"
        )
    if any(node in r for r in routes[: q.vehicle]):
        raise QuestionError(f"customer {stop(node)} is served by an earlier vehicle")
    states, _ = instance.walk(prefix)
    if instance.has_windows:
        arrival = (
            states.time[-1]
            + instance.service_time[prefix[-1]]
            + instance.distances[prefix[-1], node]
        )
        raise QuestionError(
            f"{stop(node)} cannot be reached in time {after}: arrival {when(arrival)}, after it "
            f"closes at {when(instance.windows[node, 1])}"
        )
    if instance.has_capacity:
        raise QuestionError(
            f"customer {stop(node)}'s demand {int(instance.demands[node])} does not fit the "
            f"remaining capacity {int(states.remaining_capacity[-1])} {after}"
        )
    raise QuestionError(f"{stop(node)} is no alternative {after}")  # pragma: no cover


def _cf_prefix(routes: Routes, question: WhyNotQuestion) -> tuple[int, ...]:
    before = join_routes(routes[: question.vehicle]) if question.vehicle else (0,)
    own = routes[question.vehicle][: question.step]
    return (*before, *own[1:], question.alternative)


def counterfactual(
    instance: RoutingInstance,
    solution: Solution | Sequence[Sequence[int]],
    question: WhyNotQuestion,
    solver: Solver | None = None,
    *,
    defer_solver: Solver | None = None,
    names: Sequence[str] | None = None,
    clock: Callable[[float], str] | None = None,
) -> CounterfactualRoute:
    """Solve the counterfactual route of a why-not question (module docstring).

    Parameters
    ----------
    instance : RoutingInstance
        The instance the solution belongs to.
    solution : Solution or sequence of routes
        The actual solution.
    question : WhyNotQuestion
        Validated against the solution first.
    solver : Solver, optional
        Completes the route (OR-Tools with a deterministic limit by default).
        When it finds no completion that visits every required customer, an
        OR-Tools best-effort search visits as many as it can.
    defer_solver : Solver, optional
        Tries the "skip another customer instead of the displaced one" variants
        (one solve per candidate, so it should be fast); ``solver`` by default.
    names, clock : optional
        Stop names and a clock formatter: a question the route cannot take is then
        refused in them (:func:`check_question`).

    Raises
    ------
    QuestionError
        When the question does not fit the route.
    SolveError
        When not even a best-effort completion exists.
    """
    routes = solution.routes if isinstance(solution, Solution) else solution
    routes = check_question(instance, routes, question, names, clock)
    solver = solver or OrToolsSolver.deterministic(100)
    prefix = _cf_prefix(routes, question)
    try:
        cf = solver.solve(instance, prefix)
        cf_routes, name, skipped = cf.routes, cf.solver, ()
    except SolveError:
        if not instance.visits_all:
            raise
        cf_routes, skipped = _best_effort(instance, prefix, solver)
        displaced = routes[question.vehicle][question.step]
        cf_routes, skipped = _defer_displaced(
            instance, prefix, defer_solver or solver, displaced, cf_routes, skipped
        )
        name = f"{solver.name} (best effort)"
    route = routes[question.vehicle]
    return CounterfactualRoute(
        question=question,
        actual_edge=(route[question.step - 1], route[question.step]),
        counterfactual_edge=(route[question.step - 1], question.alternative),
        routes=cf_routes,
        prefix=prefix,
        skipped=tuple(skipped),
        evaluation=instance.evaluate(cf_routes),
        solver=name,
    )


def _best_effort(instance: RoutingInstance, prefix: tuple[int, ...], solver: Solver):
    """Visit every customer still reachable: drop the unreachable ones, then solve the rest.

    Customers that cannot be reached from the prefix's end even directly are
    skipped for sure; the rest is solved as usual on the remaining nodes, and
    only if that fails too an OR-Tools search maximises the visited count.
    """
    free = np.array([j for j in range(1, instance.num_nodes) if j not in prefix], dtype=np.int64)
    ok = (
        reachable_after(instance, prefix, free)
        if instance.has_windows
        else np.ones(free.size, bool)
    )
    keep = [0, *[v for v in prefix if v != 0], *free[ok].tolist()]

    def solve_or_visit_most(sub, sub_prefix):
        try:
            return solver.solve(sub, sub_prefix).routes
        except SolveError:
            # a solver that declares best effort does it; else OR-Tools' bounded search
            best = (
                solver if solver.visits_most else OrToolsSolver(time_limit=2.0, solution_limit=200)
            )
            return best.solve_visiting_most(sub, sub_prefix)[0]

    cf_routes = _solve_on(instance, keep, prefix, solve_or_visit_most)
    visited = {v for r in cf_routes for v in r}
    return cf_routes, tuple(j for j in range(1, instance.num_nodes) if j not in visited)


def _solve_on(instance: RoutingInstance, keep: list[int], prefix: tuple[int, ...], solve):
    """``solve(sub_instance, sub_prefix) -> routes`` on ``instance`` restricted to ``keep``
    (depot first), with the routes mapped back to the original node ids."""
    local = {v: i for i, v in enumerate(keep)}
    sub_routes = solve(instance.subset(keep), tuple(local[v] for v in prefix))
    return tuple(tuple(keep[i] for i in r) for r in sub_routes)


def _defer_displaced(instance, prefix, solver, displaced, cf_routes, skipped):
    """Keep the actual next stop when the detour costs exactly one customer.

    A why-not question defers the stop it replaces, it does not cancel it: when
    the best effort skips only that stop, drop instead the one other customer
    whose removal lets every remaining one be visited with the shortest route
    (the paper's Kyoto example: going to Kiyomizu-dera first keeps Ginkaku-ji
    and gives up the Geishinkan tour).
    """
    if tuple(skipped) != (displaced,):
        return cf_routes, skipped
    best = None
    for drop in sorted({v for r in cf_routes for v in r} - set(prefix) - {0}):
        keep = [v for v in range(instance.num_nodes) if v != drop]
        try:
            candidate = _solve_on(instance, keep, prefix, lambda i, p: solver.solve(i, p).routes)
        except SolveError:
            continue
        length = instance.evaluate(candidate).length
        if best is None or length < best[0]:
            best = (length, candidate, (drop,))
    return (best[1], best[2]) if best else (cf_routes, skipped)


def sample_question(
    rng: np.random.Generator, instance: RoutingInstance, solution
) -> WhyNotQuestion:
    """Draw a question uniformly over the steps that have an alternative, then over those.

    Unlike the reference (which never asked about the first or the last edge,
    the reference code), every step is eligible, the first and the last included,
    when some other node could have been taken there.

    Raises
    ------
    QuestionError
        When no step of the solution has any alternative.
    """
    routes = solution.routes if isinstance(solution, Solution) else instance.check_routes(solution)
    steps = [
        (v, t, options)
        for v, route in enumerate(routes)
        for t in range(1, len(route))
        if (options := alternatives(instance, routes, v, t))
    ]
    if not steps:
        raise QuestionError("no step of this solution has an alternative node to ask about")
    vehicle, step, options = steps[int(rng.integers(len(steps)))]
    return WhyNotQuestion(vehicle, step, int(options[int(rng.integers(len(options)))]))
