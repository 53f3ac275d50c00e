"""The edge annotator (the paper's Algorithm 1): every edge of a route gets its intention.

At step ``t`` of a vehicle route ``r`` the edge ``r[t-1] -> r[t]`` is compared
with the *compared problems* of the instance's problem (in label order),
each solved on the *kept* nodes with the prefix ``r[:t]`` fixed. The edge
gets the first class whose compared problem it agrees with, else the last
class.

==========  ================================  =========================  ==========================================
problem     kept nodes (besides the prefix)   compared problems          classes
==========  ================================  =========================  ==========================================
tsptw       reachable in time                 TSP                        route_length, time_window
pctsp       every node (reference)            TSP                        route_length, prize_penalty
pctsptw     reachable in time                 TSP, TSPTW (the paper)     route_length, time_window, prize_penalty
cvrp        not served by an earlier vehicle  TSP                        route_length, capacity
            and fitting the remaining load
==========  ================================  =========================  ==========================================

The CVRP row is rex's rule (``kept_rule="unserved"``). The reference code
keeps the customers *other* vehicles served too, when they fit the remaining
load (``kept_rule="reference"``): each vehicle is then labelled as
if it were alone, and the class ratio moves from 70.9 : 29.1 to 51.7 : 48.3
(paper Table 2: 56.1 : 43.9; LKH labels of 150 CVRP-20 PyVRP routes).

The PCTSPTW row is the paper's text (``pctsptw_compared="tsptw"``). The
reference code compares with the TSP, then a PCTSP over the reachable nodes
with the windows removed (``pctsptw_compared="pctsp"``): an edge that
agrees with that PCTSP is ``prize_penalty``, one that agrees with neither is
``time_window`` (only the windows explain it), so the class names keep their
meaning under both rules.

*Agrees* depends on the annotator:

- ``exact`` (tie-aware, docs/architecture.md): the edge agrees when it lies on *some*
  optimal continuation, i.e. ``OPT(prefix + edge) == OPT(prefix)`` on the
  integer costs. Labels therefore do not depend on which optimal tour a
  solver returns. A TSPTW compared problem (PCTSPTW) is solved exactly up to
  ``exact_tsptw_max_free`` free nodes and by PyVRP above; when no order
  of the kept nodes meets every window, no edge can agree with it.
- ``lkh``, ``ortools``, ``concorde`` (heuristic, as the paper): the edge
  agrees when the compared route's next node is ``r[t]``; at step 1 of a
  symmetric problem either direction of the compared tour counts (the
  paper's flip rule).

``strategy="fast"`` (default) solves once per step at most: a compared route
that contains the actual edge is optimal for the longer prefix too
(principle of optimality), so while the kept set is unchanged the next step
reuses it, and a value computed for step ``t + 1`` is the one step ``t``
needed. A heuristic annotator's new solve starts from its last compared route
when the solver can use one (PyVRP for TSPTW: fewer iterations for the same
labels). ``strategy="per_step"`` re-solves everything from scratch at every step
(the paper's method), kept as the baseline the fast path is checked against.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import (
    NotProvenError,
    RexError,
    RouteError,
    SolveError,
    UnsupportedError,
    check_choice,
)
from rex.problems import get_problem
from rex.problems.base import RoutingInstance
from rex.problems.compared import (
    CLASS_NAMES,
    Comparison,
    check_pctsptw_compared,
    compared_instance,
    comparison,
)
from rex.problems.scaling import IntegerData
from rex.solvers import (
    ExactPCTSPSolver,
    ExactSolver,
    ExactTSPTWSolver,
    OrToolsSolver,
    PyVrpSolver,
    Solution,
    Solver,
    make_solver,
)

STRATEGIES = ("fast", "per_step")
_INFEASIBLE = None  # the value of a compared problem with no feasible completion


class AnnotationError(RexError):
    """A compared problem could not be solved; names instance, vehicle, step and reason."""


@dataclass(frozen=True)
class EdgeLabels:
    """The intention of every edge of a solution.

    Attributes
    ----------
    problem : str
        The annotated problem.
    class_names : tuple of str
        Names of the label values, in order.
    labels : tuple of tuple of int
        One tuple per vehicle route, label of step ``t`` at index ``t - 1``.
    annotator, strategy : str
        How the labels were made.
    solves : int
        Compared-problem solves that ran (the fast path's saving shows here).
    seconds : float
        Wall-clock time of the annotation.
    """

    problem: str
    class_names: tuple[str, ...]
    labels: tuple[tuple[int, ...], ...]
    annotator: str
    strategy: str
    solves: int = 0
    seconds: float = 0.0

    def named(self) -> list[list[str]]:
        """The labels as class names."""
        return [[self.class_names[y] for y in route] for route in self.labels]


# --------------------------------------------------------------------------- kept nodes


#: how a CVRP vehicle's kept set treats the other vehicles' customers (module docstring)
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


# --------------------------------------------------------------------------- annotators


@dataclass
class _Step:
    """One compared solve: optimal (or heuristic) value and route, in original ids."""

    value: int | None
    route: tuple[int, ...] | None
    proven: bool = True  # a proven optimum (the fast path may reuse its route)


class Annotator:
    """Base class: labels one vehicle route at a time; subclasses say when an edge agrees."""

    name: ClassVar[str] = "annotator"

    def __init__(
        self, strategy: str = "fast", kept_rule: str = "unserved", pctsptw_compared: str = "tsptw"
    ) -> None:
        check_choice(strategy, STRATEGIES, "unknown strategy", UnsupportedError)
        check_kept_rule(kept_rule)
        check_pctsptw_compared(pctsptw_compared)
        self.strategy = strategy
        self.kept_rule = kept_rule
        self.pctsptw_compared = pctsptw_compared
        self.solves = 0
        #: CPU seconds spent in each compared problem's solver (what bench/dataset_cost.py splits)
        self.cpu_by_kind: dict[str, float] = {}
        self.step = 0  # the step being labelled, named in errors

    def solver_for(self, kind: str, free: int) -> Solver:
        """The solver of compared problem ``kind`` with ``free`` free customers."""
        raise NotImplementedError

    def describe(self, problem: str | None = None) -> str:
        """One line saying which solvers, with which settings, make the labels (dataset cards).

        With ``problem``, only the solvers of that problem's compared problems are named.
        """
        if problem is None:
            kinds = ("tsp", "pctsp" if self.pctsptw_compared == "pctsp" else "tsptw")
        else:
            kinds = comparison(problem, self.pctsptw_compared).kinds
        parts = [
            f"{'TSP compared problems' if kind == 'tsp' else kind.upper()} by {self._solver_text(kind)}"
            for kind in kinds
        ]
        return f"{self.name} ({self.strategy}): " + "; ".join(parts) + self._kept_note()

    def _solver_text(self, kind: str) -> str:
        """The solver (and settings) that solve compared problem ``kind``."""
        raise NotImplementedError

    def _kept_note(self) -> str:
        """The describe() suffix naming the non-default label rules."""
        note = ""
        if self.kept_rule != "unserved":
            note += "; CVRP kept set: the reference code's (other vehicles' customers stay)"
        if self.pctsptw_compared != "tsptw":
            note += (
                "; PCTSPTW compared with the PCTSP over the reachable nodes (the reference code's)"
            )
        return note

    def _solve(self, instance, kept, kind, prefix, hint=None) -> _Step:
        """Solve compared problem ``kind`` on ``kept`` after ``prefix`` (original ids).

        ``hint``: a route of the same compared problem (original ids) the solver may
        start from, when it is a :class:`~rex.solvers.Solver` that uses hints.
        """
        if prefix[-1] == 0 and len(prefix) > 1:  # the prefix closed the tour
            if not get_problem(kind).visits_all:  # may skip: feasible once the prize is met
                local = {int(node): i for i, node in enumerate(kept)}
                closed = tuple(local[v] for v in prefix)
                data = IntegerData(compared_instance(instance, kept, kind))
                if data.prize_still_needed(closed) > 0:
                    return _Step(_INFEASIBLE, None)
                return _Step(data.objective([closed]), tuple(prefix))
            if set(kept.tolist()) <= set(prefix):
                return _Step(IntegerData(instance).route_cost(prefix), tuple(prefix))
            return _Step(_INFEASIBLE, None)
        local = {int(node): i for i, node in enumerate(kept)}
        sub = compared_instance(instance, kept, kind)
        free = len(kept) - len(set(prefix))
        solver = self.solver_for(kind, free)
        self.solves += 1
        local_prefix = tuple(local[v] for v in prefix)
        started = time.process_time()
        try:
            # Solver.solve itself ignores a hint its solver cannot use; a protocol-only
            # solver has no hint argument at all
            if hint is not None and isinstance(solver, Solver):
                solution: Solution = solver.solve(
                    sub, local_prefix, hint=tuple(local[v] for v in hint if v in local)
                )
            else:
                solution = solver.solve(sub, local_prefix)
        except SolveError as exc:
            # a time-out proves nothing: only a found-nothing answer reads as "no order
            # meets every window", so a slow exact step fails its sample instead of a label
            if get_problem(kind).has_windows and not isinstance(exc, NotProvenError):
                return _Step(_INFEASIBLE, None)  # no order meets every window: nothing agrees
            raise
        finally:
            self.cpu_by_kind[kind] = self.cpu_by_kind.get(kind, 0.0) + time.process_time() - started
        route = tuple(int(kept[i]) for i in solution.route)
        return _Step(solution.scaled_objective, route, solution.proven_optimal)

    def label_route(self, instance, routes, vehicle, compared: Comparison) -> tuple[int, ...]:
        """Labels of every step of ``routes[vehicle]``."""
        raise NotImplementedError


class ExactAnnotator(Annotator):
    """Tie-aware labels from proven optima (module docstring).

    Parameters
    ----------
    strategy : {"fast", "per_step"}
        Reuse values across steps, or re-solve both values at every step.
    kept_rule : {"unserved", "reference"}
        The CVRP kept set (:func:`kept_nodes`).
    pctsptw_compared : {"tsptw", "pctsp"}
        PCTSPTW's second compared problem (module docstring); a PCTSP is solved by
        :class:`~rex.solvers.ExactPCTSPSolver`.
    exact_tsptw_max_free : int
        Largest residual solved by the exact TSPTW; the ``ortools`` solver above it.
    ortools : Solver, optional
        The TSPTW solver for larger residuals: PyVRP (200 iterations, fixed seed) by
        default, whose TSPTW optima are strong enough that these labels agree with LKH's
        where both are right (``bench/annotate.py`` measures agreement and cost).
    """

    name: ClassVar[str] = "exact"

    def __init__(
        self,
        strategy: str = "fast",
        *,
        kept_rule: str = "unserved",
        pctsptw_compared: str = "tsptw",
        exact_tsptw_max_free: int = 12,
        ortools: Solver | None = None,
    ):
        super().__init__(strategy, kept_rule, pctsptw_compared)
        self.tsp = ExactSolver()
        self.pctsp = ExactPCTSPSolver()
        self.tsptw_small = ExactTSPTWSolver(max_free=exact_tsptw_max_free)
        self.tsptw_large = ortools or PyVrpSolver(iterations=200)

    def solver_for(self, kind: str, free: int) -> Solver:
        if kind == "tsp":
            return self.tsp
        if kind == "pctsp":
            return self.pctsp
        return self.tsptw_small if free <= self.tsptw_small.options.max_free else self.tsptw_large

    def _solver_text(self, kind: str) -> str:
        if kind == "tsp":
            return self.tsp.name
        if kind == "pctsp":
            return _settings(self.pctsp)
        return (
            f"{self.tsptw_small.name} up to {self.tsptw_small.options.max_free} free customers, "
            f"{_settings(self.tsptw_large)} above"
        )

    def label_route(self, instance, routes, vehicle, compared: Comparison) -> tuple[int, ...]:
        route = tuple(routes[vehicle])
        cache: dict[tuple, _Step] = {}
        fast = self.strategy == "fast"

        def value(kept, kind, prefix) -> _Step:
            key = (kind, tuple(kept.tolist()), prefix)
            if fast and key in cache:
                return cache[key]
            step = self._solve(instance, kept, kind, prefix)
            if fast:
                cache[key] = step
            return step

        labels = []
        for t in range(1, len(route)):
            self.step = t
            kept = kept_nodes(instance, routes, vehicle, t, self.kept_rule)
            prefix, extended = route[:t], route[: t + 1]
            label = compared.otherwise
            for kind, agreeing in zip(compared.kinds, compared.labels, strict=True):
                before = value(kept, kind, prefix)
                if before.value is _INFEASIBLE:
                    continue
                if fast and before.proven and before.route[: t + 1] == extended:
                    # the optimal route takes this edge: optimal for the longer prefix too
                    cache.setdefault((kind, tuple(kept.tolist()), extended), before)
                    label = agreeing
                    break
                after = value(kept, kind, extended)
                if after.value is not _INFEASIBLE and after.value == before.value:
                    label = agreeing
                    break
            labels.append(label)
        return tuple(labels)


class HeuristicAnnotator(Annotator):
    """The paper's comparison with a heuristic solver's compared route.

    Parameters
    ----------
    solver : Solver
        Solves the TSP compared problem (LKH, OR-Tools, Concorde).
    strategy : {"fast", "per_step"}
        Reuse an agreeing compared route while the kept set is unchanged, or
        re-solve at every step.
    kept_rule : {"unserved", "reference"}
        The CVRP kept set (:func:`kept_nodes`).
    pctsptw_compared : {"tsptw", "pctsp"}
        PCTSPTW's second compared problem (module docstring).
    tsptw_solver : Solver, optional
        Solves the TSPTW compared problem (PCTSPTW); PyVRP by default (100
        iterations, fixed seed: faster than OR-Tools at 100 solutions, and
        closer to the optimum, bench/solvers.py; 30 iterations when started
        from the last compared route, ``hinted_iterations``).
    pctsp_solver : Solver, optional
        Solves the PCTSP compared problem (PCTSPTW under the reference rule); PyVRP by
        default (200 iterations, fixed seed).
    best_known : bool
        Compare each step with the best completion of its prefix the annotation found, not
        only with that step's own compared route: the solve after a disagreement completes
        the same prefix through the actual edge, and where that route is no dearer (on the
        same kept set) the disagreeing step agrees after all. No extra solve; off by
        default, so datasets labelled without it keep their bytes. Measure it against exact
        labels before setting it (``bench/dataset_cost.py --candidate``): it helped LKH's
        PCTSP-50 labels and hurt PyVRP's TSPTW labels of PCTSPTW-50 (docs/dataset-settings.md).
    """

    def __init__(
        self,
        solver: Solver,
        strategy: str = "fast",
        *,
        kept_rule: str = "unserved",
        pctsptw_compared: str = "tsptw",
        tsptw_solver: Solver | None = None,
        pctsp_solver: Solver | None = None,
        best_known: bool = False,
    ):
        super().__init__(strategy, kept_rule, pctsptw_compared)
        if not isinstance(best_known, bool):
            raise UnsupportedError(f"best_known must be true or false, got {best_known!r}")
        self.best_known = best_known
        self.solver = solver
        self.name = solver.name
        # a solve started from the last compared route: 30 iterations agreed with exact labels
        # as often as 100 from scratch (PCTSPTW-20, 658 edges: 99.85 %), in half the time
        self.tsptw_solver = tsptw_solver or PyVrpSolver(iterations=100, hinted_iterations=30)
        # the reference code's PCTSP (OR-Tools there); PyVRP keeps the minimum prize exactly
        self.pctsp_solver = pctsp_solver or PyVrpSolver(iterations=200)

    def solver_for(self, kind: str, free: int) -> Solver:
        return {"tsp": self.solver, "pctsp": self.pctsp_solver}.get(kind, self.tsptw_solver)

    def _solver_text(self, kind: str) -> str:
        return _settings(self.solver_for(kind, 0))

    @staticmethod
    def _tsp_meets_windows(instance, kept, prefix, carried) -> _Step | None:
        """This step's TSP route when it also meets every window: then it is a TSPTW optimum
        too (the TSP optimum bounds the TSPTW one from below), and no TSPTW solve is needed.
        In PCTSPTW-20 labels this was 14 % of the TSPTW solves."""
        tsp = carried.get("tsp")
        if (
            tsp is None
            or tsp[0] != tuple(kept.tolist())
            or tsp[1].route is None
            or tsp[1].route[: len(prefix)] != prefix
        ):
            return None
        local = {int(node): i for i, node in enumerate(kept)}
        sub = compared_instance(instance, kept, "tsptw")
        if not sub.evaluate([tuple(local[v] for v in tsp[1].route)]).feasible:
            return None
        return tsp[1]

    def label_route(self, instance, routes, vehicle, compared: Comparison) -> tuple[int, ...]:
        route = tuple(routes[vehicle])
        fast = self.strategy == "fast"
        carried: dict[str, tuple[tuple, _Step]] = {}  # per compared problem: (kept, route)
        timed = {kind: get_problem(kind).has_windows for kind in compared.kinds}
        # best_known: per compared problem, the steps whose compared route disagreed, with
        # its kept set and value; a later solve on the same kept set is a completion of
        # their prefixes through the actual edge, so one no dearer makes them agree
        disagreed: dict[str, list[tuple[int, tuple, int]]] = {k: [] for k in compared.kinds}
        agreed_by: list[int] = []  # per step: index of the compared problem it agrees with
        otherwise = len(compared.kinds)
        for t in range(1, len(route)):
            self.step = t
            kept = kept_nodes(instance, routes, vehicle, t, self.kept_rule)
            kept_key = tuple(kept.tolist())
            prefix = route[:t]
            agreed_by.append(otherwise)
            for k, kind in enumerate(compared.kinds):
                previous = carried.get(kind)
                same_set = previous is not None and previous[0] == kept_key
                if fast and same_set and previous[1].route[:t] == prefix:
                    step = previous[1]
                else:
                    step = (
                        timed[kind] and self._tsp_meets_windows(instance, kept, prefix, carried)
                    ) or self._solve(instance, kept, kind, prefix, self._hint(carried, kind))
                    if self.best_known:
                        self._repair(disagreed[kind], kept_key, step.value, k, agreed_by)
                if step.route is None:
                    continue
                candidate = step.route
                if (
                    t == 1
                    and candidate[1] != route[1]
                    and not timed[kind]  # a timed tour has one direction
                    and instance.symmetric
                ):
                    candidate = candidate[::-1]  # step 1: either direction of the tour (flip rule)
                carried[kind] = (kept_key, _Step(step.value, candidate))
                if candidate[t] == route[t]:
                    agreed_by[-1] = k
                    break
                if step.value is not None:
                    disagreed[kind].append((t - 1, kept_key, step.value))
        names = (*compared.labels, compared.otherwise)
        return tuple(names[k] for k in agreed_by)

    @staticmethod
    def _repair(pending, kept_key, value, kind_index, agreed_by) -> None:
        """Make the pending disagreements that a new solve of the same compared problem beats
        agree with it (``best_known``): the new route completes their prefixes through their
        actual edges at no more cost than their own compared routes did."""
        if value is None:
            return
        still = []
        for index, key, theirs in pending:
            if key != kept_key:
                continue  # another kept set: another problem, the values do not compare
            if value <= theirs:
                agreed_by[index] = min(agreed_by[index], kind_index)
            else:
                still.append((index, key, theirs))
        pending[:] = still

    def _hint(self, carried, kind) -> tuple[int, ...] | None:
        """The last route of ``kind`` (fast strategy): one fixed node away from the answer,
        so a solver that starts from it needs fewer iterations.

        The step's TSP route was tried as the first TSPTW hint too and dropped: where it
        broke windows PyVRP kept a worse TSPTW optimum from it than from scratch
        (PCTSPTW-20 seed 305: 5,107,015 against 5,100,444).
        """
        found = carried.get(kind)
        if self.strategy != "fast" or found is None:
            return None
        return found[1].route  # on a smaller kept set, the nodes left out are dropped


def _settings(solver: Solver) -> str:
    """``name (option=value, ...)`` of a solver, its options as configured."""
    options = getattr(solver, "options", None)
    if options is None or not dataclasses.is_dataclass(options):
        return solver.name
    values = ", ".join(f"{k}={v}" for k, v in dataclasses.asdict(options).items())
    return f"{solver.name} ({values})"


ANNOTATORS = ("exact", "lkh", "ortools", "concorde")


def check_annotator_name(name: str) -> None:
    """Raise :class:`UnsupportedError` naming ``name`` unless it is one of :data:`ANNOTATORS`."""
    check_choice(name, ANNOTATORS, "unknown annotator", UnsupportedError)


def make_annotator(
    name: str,
    strategy: str = "fast",
    *,
    kept_rule: str = "unserved",
    pctsptw_compared: str = "tsptw",
    tsptw_solver: dict | None = None,
    pctsp_solver: dict | None = None,
    best_known: bool = False,
    **solver_options,
) -> Annotator:
    """Build annotator ``name`` (``exact``, ``lkh``, ``ortools``, ``concorde``).

    For ``ortools`` the default is deterministic: 100 solutions, no time limit.
    ``kept_rule`` picks the CVRP kept set (:func:`kept_nodes`), ``pctsptw_compared``
    PCTSPTW's second compared problem (:func:`comparison`). ``tsptw_solver``: the
    :class:`~rex.solvers.PyVrpOptions` of a heuristic annotator's TSPTW solver (PCTSPTW's
    compared TSPTW; its defaults when None), ``pctsp_solver`` those of its PCTSP solver (the
    reference rule's compared PCTSP). ``best_known``: :class:`HeuristicAnnotator`'s option
    of that name. The other keywords are the solver's options.
    """
    check_annotator_name(name)  # the rules are checked by the annotator itself
    rules = {"kept_rule": kept_rule, "pctsptw_compared": pctsptw_compared}
    if name == "exact":
        for given, option in ((tsptw_solver, "tsptw_solver"), (pctsp_solver, "pctsp_solver")):
            if given is not None:
                raise UnsupportedError(f"the exact annotator takes no {option} options")
        if best_known:
            raise UnsupportedError("best_known is for heuristic annotators; exact labels need none")
        return ExactAnnotator(strategy, **rules, **solver_options)
    if name == "ortools":  # the deterministic preset unless told otherwise
        solver = OrToolsSolver.deterministic(**solver_options)
    else:
        solver = make_solver(name, **solver_options)
    tsptw = None if tsptw_solver is None else PyVrpSolver(**tsptw_solver)
    # the options override the annotator's default PCTSP solver's, not PyVRP's own defaults
    pctsp = None if pctsp_solver is None else PyVrpSolver(**{"iterations": 200, **pctsp_solver})
    return HeuristicAnnotator(
        solver, strategy, **rules, tsptw_solver=tsptw, pctsp_solver=pctsp, best_known=best_known
    )


# --------------------------------------------------------------------------- entry point


def annotate(
    instance: RoutingInstance,
    solution: Solution | Sequence[Sequence[int]],
    annotator: Annotator | str = "exact",
    *,
    strategy: str | None = None,
    instance_id: str | None = None,
) -> EdgeLabels:
    """Label every edge of every vehicle route of ``solution``.

    Parameters
    ----------
    instance : RoutingInstance
        A TSPTW, PCTSP, PCTSPTW or CVRP instance.
    solution : Solution or sequence of routes
        A feasible solution of ``instance``.
    annotator : Annotator or str
        An annotator or its name (``exact``, ``lkh``, ``ortools``, ``concorde``).
    strategy : {"fast", "per_step"}, optional
        Overrides the annotator's strategy when given with a name.
    instance_id : str, optional
        Named in errors (e.g. the dataset seed).

    Returns
    -------
    EdgeLabels

    Raises
    ------
    AnnotationError
        When a compared problem cannot be solved (names the step).
    RouteError
        When the solution is malformed; infeasible solutions are refused too.
    """
    if instance.problem not in CLASS_NAMES:
        raise UnsupportedError(
            f"cannot annotate {instance.problem!r}; annotatable problems: {sorted(CLASS_NAMES)}"
        )
    if isinstance(annotator, str):
        annotator = make_annotator(annotator, strategy or "fast")
    routes = solution.routes if isinstance(solution, Solution) else instance.check_routes(solution)
    evaluation = instance.evaluate(routes)
    if not evaluation.feasible:
        raise RouteError(f"cannot annotate an infeasible solution: {evaluation.violation.message}")
    compared = comparison(instance.problem, annotator.pctsptw_compared)
    started, solves_before = time.perf_counter(), annotator.solves
    labels = []
    for vehicle in range(len(routes)):
        try:
            labels.append(annotator.label_route(instance, routes, vehicle, compared))
        except (SolveError, UnsupportedError) as exc:
            where = (
                f"instance {instance_id}"
                if instance_id is not None
                else f"{instance.problem}-{instance.customers} instance"
            )
            raise AnnotationError(
                f"{where}, vehicle {vehicle}, step {annotator.step}: {annotator.name} failed: {exc}"
            ) from exc
    return EdgeLabels(
        problem=instance.problem,
        class_names=CLASS_NAMES[instance.problem],
        labels=tuple(labels),
        annotator=annotator.name,
        strategy=annotator.strategy,
        solves=annotator.solves - solves_before,
        seconds=time.perf_counter() - started,
    )


def class_ratio_per_step(label_sequences: Sequence[Sequence[int]], num_classes: int) -> np.ndarray:
    """Share of each class at each step over many labelled routes, shape ``(max_steps, C)``.

    Row ``t - 1`` averages the routes that have a step ``t`` (the paper's Fig. 3).
    """
    longest = max((len(s) for s in label_sequences), default=0)
    counts = np.zeros((longest, num_classes))
    for sequence in label_sequences:
        for t, label in enumerate(sequence):
            counts[t, label] += 1
    totals = counts.sum(axis=1, keepdims=True)
    return np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)


def annotate_visited(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    annotator: Annotator | str = "exact",
    *,
    instance_id: str | None = None,
) -> EdgeLabels:
    """Label ``routes`` on the nodes they visit (a best-effort route that skips customers).

    Where every customer must be visited, a route that skips some is
    labelled on the instance restricted to the visited nodes.
    """
    visited = sorted({int(v) for r in routes for v in r})
    if not instance.visits_all or len(visited) == instance.num_nodes:
        return annotate(instance, routes, annotator, instance_id=instance_id)
    local = {v: i for i, v in enumerate(visited)}
    return annotate(
        instance.subset(visited),
        [[local[int(v)] for v in r] for r in routes],
        annotator,
        instance_id=instance_id,
    )
