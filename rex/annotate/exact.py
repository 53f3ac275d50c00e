"""Tie-aware labels from proven optima (the audit's reference)."""

from __future__ import annotations

from typing import ClassVar

from rex.annotate.base import _INFEASIBLE, Annotator, _settings, _Step
from rex.annotate.kept import kept_nodes
from rex.problems.compared import Comparison
from rex.solvers import ExactPCTSPSolver, ExactSolver, ExactTSPTWSolver, PyVrpSolver, Solver


class ExactAnnotator(Annotator):
    """Tie-aware labels from proven optima (:mod:`rex.annotate`).

    Parameters
    ----------
    strategy : {"fast", "per_step"}
        Reuse values across steps, or re-solve both values at every step.
    kept_rule : {"unserved", "reference"}
        The CVRP kept set (:func:`kept_nodes`).
    pctsptw_compared : {"tsptw", "pctsp"}
        PCTSPTW's second compared problem (:mod:`rex.annotate`); a PCTSP is solved by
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
