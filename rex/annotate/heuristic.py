"""The paper's labels: each step's compared route from a heuristic solver."""

from __future__ import annotations

from rex.annotate.base import Annotator, _settings, _Step
from rex.annotate.kept import kept_nodes
from rex.errors import UnsupportedError
from rex.problems import get_problem
from rex.problems.compared import Comparison, compared_instance
from rex.solvers import PyVrpSolver, Solver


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
        PCTSPTW's second compared problem (:mod:`rex.annotate`).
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
