"""Try solvers in order: the first that serves the instance and prefix answers."""

from __future__ import annotations

from collections.abc import Sequence

from rex.errors import UnsupportedError
from rex.problems.base import RoutingInstance
from rex.solvers.base import Solution, Solver


class SolverChain:
    """Ask each solver in turn; one that refuses (``UnsupportedError``) passes to the next.

    A ``SolveError`` is an answer (e.g. an exact solver proving there is no
    completion) and is raised, not retried. Used for explanations: the exact
    TSPTW solver for small residuals (fast, and proves infeasibility at once),
    OR-Tools for the rest.
    """

    def __init__(self, solvers: Sequence[Solver]) -> None:
        if not solvers:
            raise ValueError("a solver chain needs at least one solver")
        self.solvers = tuple(solvers)
        self.name = "+".join(s.name for s in self.solvers)

    def supports(self, instance: RoutingInstance) -> bool:
        """Whether any solver of the chain serves ``instance``."""
        return any(s.supports(instance) for s in self.solvers)

    def solve(self, instance: RoutingInstance, prefix: Sequence[int] = (0,)) -> Solution:
        """The first accepting solver's solution."""
        reasons = []
        for solver in self.solvers:
            if not solver.supports(instance):
                continue
            try:
                return solver.solve(instance, prefix)
            except UnsupportedError as exc:
                reasons.append(f"{solver.name}: {exc}")
        raise UnsupportedError(f"no solver of the chain serves this: {'; '.join(reasons)}")
