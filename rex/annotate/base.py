"""What every annotator shares: one compared solve, its solvers and their description."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import ClassVar

from rex.annotate.kept import check_kept_rule
from rex.errors import NotProvenError, SolveError, UnsupportedError, check_choice
from rex.problems import get_problem
from rex.problems.compared import Comparison, check_pctsptw_compared, compared_instance, comparison
from rex.problems.scaling import IntegerData
from rex.solvers import Solution, Solver

STRATEGIES = ("fast", "per_step")
_INFEASIBLE = None  # the value of a compared problem with no feasible completion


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


def _settings(solver: Solver) -> str:
    """``name (option=value, ...)`` of a solver, its options as configured."""
    options = getattr(solver, "options", None)
    if options is None or not dataclasses.is_dataclass(options):
        return solver.name
    values = ", ".join(f"{k}={v}" for k, v in dataclasses.asdict(options).items())
    return f"{solver.name} ({values})"
