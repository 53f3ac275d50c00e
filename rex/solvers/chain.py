"""Try solvers in order: the first that serves the instance and prefix answers."""

from __future__ import annotations

from collections.abc import Sequence

from rex.errors import NotProvenError, SolveError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.solvers.base import RawResult, Solution, Solver


class SolverChain(Solver):
    """Ask each solver in turn; one that refuses (``UnsupportedError``) passes to the next.

    A ``SolveError`` of a solver that proves infeasibility (``proves_infeasibility``:
    the exact solvers) is an answer and is raised; a heuristic's ``SolveError`` (it
    found nothing, which proves nothing), or an exact solver's ``NotProvenError`` (its
    time ran out), passes to the next solver, and the last one's is raised. Used for
    explanations: the exact TSPTW solver for small residuals (fast, and proves
    infeasibility at once), OR-Tools for the rest.
    """

    def __init__(self, solvers: Sequence[Solver]) -> None:
        if not solvers:
            raise ValueError("a solver chain needs at least one solver")
        self.solvers = tuple(solvers)
        self.name = "+".join(s.name for s in self.solvers)
        self.problems = frozenset().union(*(s.problems for s in self.solvers))
        self.visits_most = any(s.visits_most for s in self.solvers)

    def supports(self, instance: RoutingInstance) -> bool:
        """Whether any solver of the chain serves ``instance``."""
        return any(s.supports(instance) for s in self.solvers)

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        solution = self._first(instance, prefix)
        return RawResult(
            solution.routes, solution.scaled_objective, solution.proven_optimal, solution.solver
        )

    def solve_visiting_most(self, instance: RoutingInstance, prefix: Sequence[int] = (0,)):
        """The first member that offers it (see :meth:`Solver.solve_visiting_most`)."""
        for solver in self.solvers:
            if solver.visits_most and solver.supports(instance):
                return solver.solve_visiting_most(instance, prefix)
        return super().solve_visiting_most(instance, prefix)

    def _first(self, instance: RoutingInstance, prefix: Sequence[int]) -> Solution:
        """The first accepting solver's solution."""
        reasons, failed = [], None
        for solver in self.solvers:
            if not solver.supports(instance):
                continue
            try:
                return solver.solve(instance, prefix)
            except UnsupportedError as exc:
                reasons.append(f"{solver.name}: {exc}")
            except SolveError as exc:
                if getattr(solver, "proves_infeasibility", False) and not isinstance(
                    exc, NotProvenError
                ):
                    raise
                failed = exc
                reasons.append(f"{solver.name}: {exc}")
        if failed is not None:
            raise SolveError(f"no solver of the chain found a completion: {'; '.join(reasons)}")
        raise UnsupportedError(f"no solver of the chain serves this: {'; '.join(reasons)}")
