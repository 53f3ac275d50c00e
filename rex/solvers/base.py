"""The solver interface: ``solve(instance, prefix) -> Solution``.

Every adapter inherits :class:`Solver`, which does what all of them share:
reject a problem the adapter does not serve, validate the prefix before any
solver runs, answer the trivial completions itself, time the call, and check
the adapter's answer (feasible, prefix honoured) before returning it. An
adapter only implements :meth:`Solver._solve`.
"""

from __future__ import annotations

import abc
import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from rex.errors import SolveError, UnsupportedError
from rex.problems.base import Routes, RoutingInstance, join_routes, split_flat_route
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.problems.timing import reachable_after


@dataclass(frozen=True)
class Solution:
    """A solver's answer.

    Attributes
    ----------
    routes : tuple of tuple of int
        One route per used vehicle, each from depot 0 to depot 0.
    solver : str
        Name of the solver that produced it.
    seconds : float
        Wall-clock time of the solve.
    scaled_objective : int or None
        The objective on the solver's integer scale (``IntegerData``), when known.
    proven_optimal : bool
        True when the solver proved optimality (the exact solver).
    """

    routes: Routes
    solver: str = ""
    seconds: float = 0.0
    scaled_objective: int | None = None
    proven_optimal: bool = False

    @property
    def flat(self) -> tuple[int, ...]:
        """The routes joined at the depot: ``(0, 4, 2, 0, 5, 1, 0)``."""
        return join_routes(self.routes)

    @property
    def route(self) -> tuple[int, ...]:
        """The single route of a one-vehicle solution."""
        if len(self.routes) != 1:
            raise ValueError(f"solution has {len(self.routes)} routes; use .routes")
        return self.routes[0]

    def as_arrays(self) -> tuple[np.ndarray, ...]:
        """The routes as int64 arrays."""
        return tuple(np.asarray(r, dtype=np.int64) for r in self.routes)


@dataclass(frozen=True)
class RawResult:
    """What an adapter's ``_solve`` hands back to :class:`Solver`."""

    routes: Sequence[Sequence[int]]
    scaled_objective: int | None = None
    proven_optimal: bool = False
    solver: str | None = None  # who answered, when not this solver itself (chains, isolation)


def merge_options(options_class, options, overrides: dict):
    """``options`` (or the class defaults) with single fields overridden by keyword."""
    options = options or options_class()
    if overrides:
        options = dataclasses.replace(options, **overrides)
    return options


def free_nodes(instance: RoutingInstance, prefix: tuple[int, ...]) -> np.ndarray:
    """Customers not in the prefix, in increasing id."""
    used = set(prefix)
    return np.array([j for j in range(1, instance.num_nodes) if j not in used], dtype=np.int64)


def prefix_is_complete(instance: RoutingInstance, prefix: tuple[int, ...]) -> bool:
    """True when a one-vehicle prefix already returned to the depot."""
    return not instance.multi_vehicle and len(prefix) > 1 and prefix[-1] == 0


@runtime_checkable
class SolverProtocol(Protocol):
    """What every solver is: a name, the problems it serves, ``solve(instance, prefix)``.

    :class:`Solver` implements it as a checking template; the annotator,
    counterfactuals and explanations accept anything that has this shape.
    """

    name: str

    def supports(self, instance: RoutingInstance) -> bool: ...

    def solve(self, instance: RoutingInstance, prefix: Sequence[int] = (0,)) -> Solution: ...


class Solver(abc.ABC):
    """Base class of the solver adapters: the checking template of :class:`SolverProtocol`.

    Subclasses set :attr:`name` and :attr:`problems` and implement
    :meth:`_solve`, which receives a validated, non-trivial prefix. A solver
    that can also *visit as many customers as possible* where no completion
    visits them all sets :attr:`visits_most` and implements
    :meth:`solve_visiting_most`.
    """

    name: ClassVar[str]
    problems: ClassVar[frozenset[str]]
    #: offers :meth:`solve_visiting_most` (best effort for problems that visit every node)
    visits_most: ClassVar[bool] = False
    #: a ``SolveError`` of this solver proves that no completion exists (its
    #: ``NotProvenError``, a time limit reached, proves nothing)
    proves_infeasibility: ClassVar[bool] = False
    #: :meth:`solve` starts its search from a ``hint`` route when given one
    uses_hints: ClassVar[bool] = False

    @property
    def scale(self) -> int:
        """The integer scaling this solver works with."""
        return getattr(getattr(self, "options", None), "scale", DEFAULT_SCALE)

    def supports(self, instance: RoutingInstance) -> bool:
        """Whether this solver serves the instance's problem."""
        return instance.problem in self.problems

    def solve(
        self,
        instance: RoutingInstance,
        prefix: Sequence[int] = (0,),
        *,
        hint: Sequence[int] | None = None,
    ) -> Solution:
        """Solve the rest of the route(s) after ``prefix``.

        Parameters
        ----------
        instance : RoutingInstance
            The problem instance.
        prefix : sequence of int
            The fixed beginning of the (flat) route, starting at the depot 0.
        hint : sequence of int, optional
            A route of ``instance`` believed good (e.g. the last answer before
            the prefix grew): a solver that can start a search from a solution
            does (see :attr:`uses_hints`); the others ignore it. The answer is
            checked as always; a hint never has to be feasible.

        Returns
        -------
        Solution
            A feasible solution whose flat route starts with ``prefix``.

        Raises
        ------
        UnsupportedError
            The solver does not serve this problem (see ``CAPABILITIES``).
        RouteError
            The prefix is malformed or already infeasible (names the node).
        SolveError
            No feasible completion was found (says why).
        """
        if not self.supports(instance):
            raise UnsupportedError(
                f"solver {self.name!r} does not serve {instance.problem!r}; "
                f"it serves {sorted(self.problems)}"
            )
        prefix = instance.check_prefix(prefix)
        started = time.perf_counter()
        raw = self._trivial(instance, prefix)
        if raw is None:
            self._check_reachable(instance, prefix)
            raw = (
                self._solve(instance, prefix)
                if hint is None or not self.uses_hints
                else self._solve_hinted(instance, prefix, tuple(int(v) for v in hint))
            )
        seconds = time.perf_counter() - started
        return self._finalize(instance, prefix, raw, seconds)

    @abc.abstractmethod
    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        """Solve a non-trivial completion of a validated prefix."""

    def _solve_hinted(
        self, instance: RoutingInstance, prefix: tuple[int, ...], hint: tuple[int, ...]
    ) -> RawResult:
        """:meth:`_solve` starting from ``hint`` (only called when :attr:`uses_hints`)."""
        return self._solve(instance, prefix)

    def solve_visiting_most(
        self, instance: RoutingInstance, prefix: Sequence[int] = (0,)
    ) -> tuple[Routes, tuple[int, ...]]:
        """Routes visiting as many customers as possible after ``prefix``, and the ones skipped.

        Raises
        ------
        UnsupportedError
            Unless the solver declares :attr:`visits_most`.
        """
        raise UnsupportedError(f"solver {self.name!r} cannot visit-as-many-as-possible")

    # ---- shared steps

    def _trivial(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult | None:
        """Completions that need no search: a closed route, or at most one node left to visit."""
        if prefix_is_complete(instance, prefix):
            return RawResult([prefix], proven_optimal=True)
        free = free_nodes(instance, prefix)
        if instance.multi_vehicle:
            if free.size == 0:
                flat = prefix if prefix[-1] == 0 else (*prefix, 0)
                return RawResult(split_flat_route(flat), proven_optimal=True)
            return None
        if instance.visits_all and free.size <= 1:
            return RawResult([(*prefix, *free.tolist(), 0)], proven_optimal=True)
        return None

    @staticmethod
    def _check_reachable(instance: RoutingInstance, prefix: tuple[int, ...]) -> None:
        """For problems that visit every node, fail fast when a window can no longer be met."""
        if not instance.visits_all or not instance.has_windows:
            return
        free = free_nodes(instance, prefix)
        ok = reachable_after(instance, prefix, free)
        if not ok.all():
            late = int(free[~ok][0])
            raise SolveError(
                f"infeasible prefix {list(prefix)}: customer {late} can no longer be reached "
                f"before its window closes at {instance.windows[late, 1]:.6g}"
            )

    def _finalize(
        self, instance: RoutingInstance, prefix: tuple[int, ...], raw: RawResult, seconds: float
    ) -> Solution:
        routes = instance.check_routes([tuple(int(v) for v in r) for r in raw.routes])
        flat = join_routes(routes)
        if flat[: len(prefix)] != prefix:
            raise SolveError(
                f"{self.name} returned {list(flat)}, which does not start with the prefix {list(prefix)}"
            )
        evaluation = instance.evaluate(routes)
        if not evaluation.feasible:
            raise SolveError(
                f"{self.name} returned an infeasible solution: {evaluation.violation.message}"
            )
        scaled = raw.scaled_objective
        if scaled is None:
            scaled = IntegerData(instance, self.scale).objective(routes)
        return Solution(
            routes=routes,
            solver=raw.solver or self.name,
            seconds=seconds,
            scaled_objective=scaled,
            proven_optimal=raw.proven_optimal,
        )
