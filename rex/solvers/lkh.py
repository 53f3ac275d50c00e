"""LKH-3 adapter through the ``LKHpy`` wheel: TSP with a fixed prefix, and CVRP.

LKH runs in-process (no subprocess per solve); its problem and parameter
files live in one temporary directory per process, reused by every call.
Two facts of LKHpy shape this module (docs/solvers.md):

- any input error makes LKH end the *whole process* silently, so every input
  is validated here before the call, and pipelines call it inside worker
  processes, where a crash costs a retry;
- without ``GAIN23 = NO`` the second solve in a process segfaults.
"""

from __future__ import annotations

import atexit
import itertools
import os
import shutil
import tempfile
import threading
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rex.errors import SolveError, UnsupportedError
from rex.problems.base import RoutingInstance, split_flat_route
from rex.problems.scaling import DEFAULT_SCALE, IntegerData
from rex.solvers.base import RawResult, Solver, merge_options
from rex.solvers.exact import ExactSolver, brute_force_path

# LKH multiplies costs by PRECISION (100) in an int: keep cost * 100 below 2**31.
_LKH_MAX_COST = (2**31 - 1) // 100

_workdir_lock = threading.Lock()
_run_lock = threading.Lock()  # one LKH run at a time per process (it holds the GIL anyway)
_workdirs: dict[int, str] = {}


def _memory_dir() -> str | None:
    """Where LKH's files go: ``/dev/shm`` when writable, else the default temp directory.

    LKHpy reads its input from files; in memory instead of on disk, TSPTW-20 labels cost
    about 1.1x less CPU time (alternating A/B on 30 routes, 2 busy cores).
    """
    shm = "/dev/shm"
    return shm if os.path.isdir(shm) and os.access(shm, os.W_OK) else None


#: a left-behind LKH directory is swept once it has been untouched this long (seconds): far
#: longer than one call, whose files are written just before LKH reads them
STALE_WORKDIR_SECONDS = 3600.0


def _workdir() -> str:
    """This process's LKH directory (created once, in memory when possible; removed at exit).

    A process that is killed (a Ray worker, a ``kill -9``) never runs its exit handler, so
    its directory stays behind, in memory under ``/dev/shm``; the first LKH call of every
    process sweeps those of processes that are gone and untouched for an hour
    (:func:`sweep_stale_workdirs`). If its own directory was swept while it sat idle that
    long, it is made again before the next call writes into it.
    """
    pid = os.getpid()
    with _workdir_lock:
        if pid not in _workdirs:
            sweep_stale_workdirs(_memory_dir() or tempfile.gettempdir())
            path = tempfile.mkdtemp(prefix=f"rex-lkh-{pid}-", dir=_memory_dir())
            _workdirs[pid] = path
            atexit.register(shutil.rmtree, path, True)
        os.makedirs(_workdirs[pid], exist_ok=True)
        return _workdirs[pid]


def sweep_stale_workdirs(parent: str, now: float | None = None) -> list[str]:
    """Remove the ``rex-lkh-<pid>-*`` directories under ``parent`` whose process is gone and
    whose files are all older than :data:`STALE_WORKDIR_SECONDS`; the removed paths.

    Both tests must hold: a process of another pid namespace (a container sharing
    ``/dev/shm``) may look gone from here, but a live one rewrites its files at every call.
    """
    import time

    now = time.time() if now is None else now
    removed = []
    try:
        entries = [e for e in os.scandir(parent) if e.name.startswith("rex-lkh-") and e.is_dir()]
    except OSError:
        return removed
    for entry in entries:
        pid_text = entry.name.split("-")[2]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        try:
            times = [entry.stat().st_mtime] + [f.stat().st_mtime for f in os.scandir(entry.path)]
        except OSError:
            continue
        if now - max(times) > STALE_WORKDIR_SECONDS:
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(entry.path)
    return removed


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (as seen from this pid namespace)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


@dataclass(frozen=True)
class LkhOptions:
    """LKH parameters; the defaults are the paper's (RUNS 1, MAX_TRIALS 10, PATCHING 2/3, seed 1234).

    Parameters
    ----------
    runs, max_trials, patching_a, patching_c, move_type, seed : int
        The LKH parameters of the same names. ``move_type`` is the k of LKH's sequential
        k-opt moves (at least 2): 3 labels TSPTW-50 1.56x faster than 5 (docs/dataset-settings.md).
    cvrp_patching : bool
        Apply ``patching_a`` / ``patching_c`` to CVRP too. Off by default: with
        them a CVRP-20 solve takes 14 s instead of 0.2 s.
    contract_prefix : bool
        Solve a TSP prefix as its residual: the prefix ``0 -> ... -> c`` becomes
        the one fixed edge ``0 - c`` of a tour through ``0``, ``c`` and the free
        customers, so LKH works on ``free + 2`` nodes instead of all of them, and
        a residual of at most ``exact_max_free`` customers is solved by
        enumeration (optimal, and below the size where LKH's search pays).
        Off by default, so datasets labelled with the full-matrix model keep
        their bytes.
    exact_max_free : int
        Largest residual the contracted model enumerates (0..9).
    initial_period : int or None
        LKH's ``INITIAL_PERIOD``: the length of the first period of the
        subgradient ascent that builds the candidate edges (None: LKH's own,
        half the dimension). The ascent is most of a small solve's time.
    candidate_set : {"alpha", "popmusic"}
        How LKH picks each node's candidate edges: ``"alpha"`` (its default) from the
        alpha-nearness of a subgradient ascent, ``"popmusic"`` from the edges of many
        locally optimised tours (LKH's ``CANDIDATE_SET_TYPE = POPMUSIC``), which skips the
        ascent. With ``popmusic_solutions: 20`` PCTSP-50's label solves run 2.3x faster at
        nearly the same tour costs, but the labels lose 0.5 pp of agreement with exact ones,
        so no shipped config takes it (docs/dataset-settings.md).
    popmusic_solutions : int or None
        LKH's ``POPMUSIC_SOLUTIONS``, the tours the candidates are drawn from (None: LKH's
        own, 50); only with ``candidate_set: popmusic``.
    vehicles : int or None
        CVRP fleet size (default: ``ceil(2 * demand / capacity) + 1``).
    scale : int
        Integer scaling of distances.
    """

    runs: int = 1
    max_trials: int = 10
    patching_a: int = 2
    patching_c: int = 3
    move_type: int = 5
    seed: int = 1234
    cvrp_patching: bool = False
    contract_prefix: bool = False
    exact_max_free: int = 6
    initial_period: int | None = None
    candidate_set: str = "alpha"
    popmusic_solutions: int | None = None
    vehicles: int | None = None
    scale: int = DEFAULT_SCALE

    def __post_init__(self) -> None:
        # LKH reads its parameters as C ints and ends the whole process (module notes) on a
        # value it rejects, so every field is checked here, with its range, before any call
        for name, nullable in (
            ("runs", False),
            ("max_trials", False),
            ("initial_period", True),  # null: LKH's own
            ("popmusic_solutions", True),  # null: LKH's own
            ("vehicles", True),  # null: from the demand
            ("scale", False),
        ):
            value = getattr(self, name)
            if not (nullable and value is None):
                _check_int(name, value, 1, "a positive integer" + (" or null" if nullable else ""))
        _check_int(
            "move_type", self.move_type, 2, "an integer of at least 2 (the k of its k-opt moves)"
        )
        if not isinstance(self.exact_max_free, int) or not 0 <= self.exact_max_free <= 9:
            raise UnsupportedError(
                f"LKH exact_max_free must be an integer in 0..9, got {self.exact_max_free!r}"
            )
        for name in ("cvrp_patching", "contract_prefix"):
            if not isinstance(getattr(self, name), bool):
                raise UnsupportedError(
                    f"LKH {name} must be true or false, got {getattr(self, name)!r}"
                )
        for name in ("patching_a", "patching_c", "seed"):
            _check_int(name, getattr(self, name), 0, "a non-negative integer")
        if self.candidate_set not in _CANDIDATE_SETS:
            raise UnsupportedError(
                f"LKH candidate_set must be one of {', '.join(_CANDIDATE_SETS)}, "
                f"got {self.candidate_set!r}"
            )
        if self.popmusic_solutions is not None and self.candidate_set != "popmusic":
            raise UnsupportedError(
                f"LKH popmusic_solutions ({self.popmusic_solutions}) applies only with "
                f"candidate_set: popmusic, got candidate_set: {self.candidate_set}"
            )


#: LKH's candidate-set rules by their rex names (see ``LkhOptions.candidate_set``)
_CANDIDATE_SETS = ("alpha", "popmusic")


#: the largest value LKH reads into one of its (C int) parameters
_LKH_MAX_INT = 2**31 - 1


def _check_int(name: str, value, low: int, expected: str) -> None:
    """Raise :class:`UnsupportedError` naming ``value`` unless it is an int in ``low..2**31-1``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= _LKH_MAX_INT:
        raise UnsupportedError(
            f"LKH {name} must be {expected}, at most {_LKH_MAX_INT}, got {value!r}"
        )


class LkhSolver(Solver):
    """LKH-3 for the TSP (prefix as fixed edges) and the CVRP (empty prefix only).

    Parameters
    ----------
    options : LkhOptions, optional
        LKH parameters; keyword arguments override single fields.

    Notes
    -----
    LKH-3 occasionally returns a TSP tour that breaks the fixed prefix edges;
    that prefix is then completed by :class:`~rex.solvers.exact.ExactSolver`
    (counted in ``prefix_fallbacks``) instead of failing the solve.
    """

    name: ClassVar[str] = "lkh"
    problems: ClassVar[frozenset[str]] = frozenset({"tsp", "cvrp"})

    def __init__(self, options: LkhOptions | None = None, **overrides) -> None:
        self.options = merge_options(LkhOptions, options, overrides)
        #: prefixes LKH broke and the exact solver completed instead
        self.prefix_fallbacks = 0

    def supports(self, instance: RoutingInstance) -> bool:
        """TSP and CVRP with symmetric distances (LKHpy cannot run ATSP)."""
        return super().supports(instance) and instance.symmetric

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        data = IntegerData(instance, self.options.scale)
        cost = data.cost
        if cost.max() > _LKH_MAX_COST:
            raise UnsupportedError(
                f"LKH costs must stay below {_LKH_MAX_COST}; the largest is {int(cost.max())}: "
                "pass a smaller scale"
            )
        if instance.has_capacity:
            if len(prefix) > 1:
                raise UnsupportedError(
                    f"LKH cannot fix a CVRP prefix ({list(prefix)}); use the ortools solver"
                )
            tour = self._run(self._cvrp_problem(instance, cost), cvrp=True)
            tour = np.where(tour >= instance.num_nodes, 0, tour)
            routes = split_flat_route(_rotate_to_depot(tour.tolist()))
        elif self.options.contract_prefix and len(prefix) > 1:
            routes = (self._contracted_route(cost, prefix),)
        else:
            tour = self._run(self._tsp_problem(cost, prefix), cvrp=False)
            route = _rotate_to_depot(tour.tolist())
            if len(prefix) > 1 and route[1] != prefix[1]:
                route = route[::-1]
            if tuple(route[: len(prefix)]) != prefix:
                # LKH-3 now and then returns a tour that breaks FIXED_EDGES (5 of 158K CVRP-20
                # instances' compared TSPs, all with <= 10 free nodes): complete exactly instead
                self.prefix_fallbacks += 1
                return ExactSolver(scale=self.options.scale)._solve(instance, prefix)
            routes = (tuple(route),)
        return RawResult(routes, scaled_objective=data.objective(routes))

    def _contracted_route(self, cost: np.ndarray, prefix: tuple[int, ...]) -> tuple[int, ...]:
        """The route ``prefix + path``: the cheapest ``c -> free -> 0`` path LKH finds on the
        residual nodes ``[0, c, *free]`` with the edge ``0 - c`` fixed (the prefix contracted;
        its cost is the same for every completion, so the best tour is the best path)."""
        used = set(prefix)
        free = np.array([j for j in range(1, cost.shape[0]) if j not in used], dtype=np.int64)
        start = prefix[-1]
        if free.size <= self.options.exact_max_free:
            return (*prefix, *brute_force_path(cost, start, free).order, 0)
        nodes = np.concatenate([[0, start], free])
        tour = self._run(self._tsp_problem(cost[np.ix_(nodes, nodes)], (0, 1)), cvrp=False)
        local = _rotate_to_depot(tour.tolist())
        if local[1] != 1:
            local = local[::-1]
        if local[1] != 1:  # LKH broke the fixed edge (see the class notes): complete exactly
            self.prefix_fallbacks += 1
            return (*prefix, *ExactSolver(scale=self.options.scale).path_on(cost, prefix).order, 0)
        return (*prefix, *(int(nodes[i]) for i in local[2:-1]), 0)

    # ---- files

    @staticmethod
    def _matrix_section(cost: np.ndarray) -> str:
        rows = "\n".join(" ".join(map(str, row)) for row in cost.tolist())
        return f"EDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\n"

    def _tsp_problem(self, cost: np.ndarray, prefix: tuple[int, ...]) -> str:
        text = f"NAME: rex\nTYPE: TSP\nDIMENSION: {cost.shape[0]}\n" + self._matrix_section(cost)
        if len(prefix) > 1:
            edges = "\n".join(f"{a + 1} {b + 1}" for a, b in itertools.pairwise(prefix))
            text += f"FIXED_EDGES_SECTION\n{edges}\n-1\n"
        return text + "EOF\n"

    def _cvrp_problem(self, instance: RoutingInstance, cost: np.ndarray) -> str:
        vehicles = self.options.vehicles
        if vehicles is None:
            vehicles = -(-2 * int(instance.demands.sum()) // instance.capacity) + 1
        demands = "\n".join(f"{i + 1} {int(q)}" for i, q in enumerate(instance.demands))
        return (
            f"NAME: rex\nTYPE: CVRP\nDIMENSION: {instance.num_nodes}\nVEHICLES: {vehicles}\n"
            f"CAPACITY: {instance.capacity}\n"
            + self._matrix_section(cost)
            + f"DEMAND_SECTION\n{demands}\nDEPOT_SECTION\n1\n-1\nEOF\n"
        )

    def _run(self, problem_text: str, *, cvrp: bool) -> np.ndarray:
        import LKHpy

        o = self.options
        directory = _workdir()
        problem_path = os.path.join(directory, "problem.txt")
        par_path = os.path.join(directory, "params.par")
        lines = [
            f"PROBLEM_FILE = {problem_path}",
            f"RUNS = {o.runs}",
            f"MAX_TRIALS = {o.max_trials}",
            f"MOVE_TYPE = {o.move_type}",
            f"SEED = {o.seed}",
            "GAIN23 = NO",
            "TRACE_LEVEL = 0",
        ]
        if not cvrp or o.cvrp_patching:
            lines += [f"PATCHING_A = {o.patching_a}", f"PATCHING_C = {o.patching_c}"]
        if o.initial_period is not None:
            lines.append(f"INITIAL_PERIOD = {o.initial_period}")
        # written only when chosen, so the default keeps LKH's own rule (and every made shard)
        if o.candidate_set == "popmusic":
            lines.append("CANDIDATE_SET_TYPE = POPMUSIC")
            if o.popmusic_solutions is not None:
                lines.append(f"POPMUSIC_SOLUTIONS = {o.popmusic_solutions}")
        if cvrp:
            lines.append("MTSP_MIN_SIZE = 0")
        with _run_lock:
            with open(problem_path, "w") as f:
                f.write(problem_text)
            with open(par_path, "w") as f:
                f.write("\n".join(lines) + "\n")
            tour = np.asarray(LKHpy.par_file(par_path), dtype=np.int64)
        if tour.size < 3:
            raise SolveError(f"LKH returned no tour (got {tour.tolist()})")
        return tour


def _rotate_to_depot(tour: list[int]) -> list[int]:
    """A closed tour ``[a, ..., a]`` rotated to start and end at node 0."""
    cycle = tour[:-1] if tour[0] == tour[-1] else tour
    start = cycle.index(0)
    cycle = cycle[start:] + cycle[:start]
    return [*cycle, 0]
