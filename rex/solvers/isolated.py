"""Run a solver in a child process, so a solver that kills its process costs one error, not the job.

LKH ends the whole process on bad input (docs/solvers.md). ``IsolatedSolver``
wraps any solver: each ``solve`` runs in a long-lived child process; if the
child dies, the call raises :class:`~rex.errors.SolveError` with the exit
reason and the next call starts a fresh child.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import ClassVar

from rex.errors import SolveError
from rex.problems.base import RoutingInstance
from rex.solvers.base import RawResult, Solution, Solver


def _solve_in_child(solver: Solver, instance: RoutingInstance, prefix) -> Solution:
    return solver.solve(instance, prefix)


class IsolatedSolver(Solver):
    """A solver that runs ``inner`` in a separate (spawned) process.

    Parameters
    ----------
    inner : Solver
        The solver to isolate; it must be picklable.
    """

    name: ClassVar[str] = "isolated"

    def __init__(self, inner: Solver) -> None:
        self.inner = inner
        self.name = inner.name
        self.problems = inner.problems
        self._pool: ProcessPoolExecutor | None = None

    def supports(self, instance: RoutingInstance) -> bool:
        """Whatever the inner solver supports."""
        return self.inner.supports(instance)

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        """Solve in the child process; a dead child becomes a :class:`SolveError`."""
        solution = self._in_child(instance, prefix)
        return RawResult(
            solution.routes, solution.scaled_objective, solution.proven_optimal, solution.solver
        )

    def _in_child(self, instance: RoutingInstance, prefix) -> Solution:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        future = self._pool.submit(_solve_in_child, self.inner, instance, tuple(prefix))
        try:
            return future.result()
        except BrokenProcessPool:
            self.close()
            raise SolveError(
                f"the {self.inner.name} solver process died while solving prefix {list(prefix)} "
                "(for LKH this means it rejected its input)"
            ) from None

    def close(self) -> None:
        """Stop the child process."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> IsolatedSolver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
