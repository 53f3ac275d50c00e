"""LKH-3 adapter, run in a child process (LKH ends its process on bad input)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rex.errors import SolveError, UnsupportedError
from rex.problems import TSPInstance, generate
from rex.solvers import IsolatedSolver, LkhSolver, Solver, make_solver
from tests.conftest import completable_prefix
from tests.solvers.helpers import assert_valid_completion


@pytest.fixture(scope="module")
def lkh():
    with IsolatedSolver(LkhSolver()) as solver:
        yield solver


def test_tsp_prefixes_are_fixed_edges(lkh, rng):
    """LKH completes random TSP prefixes, keeping them as fixed edges."""
    for seed in range(6):
        inst = generate("tsp", 20, seed)
        for prefix in [
            (0,),
            completable_prefix(inst, rng, seed),
            completable_prefix(inst, rng, seed),
        ]:
            assert_valid_completion(inst, prefix, lkh.solve(inst, prefix))


def test_lkh_is_deterministic(lkh):
    """LKH gives the same route twice for the same instance and prefix."""
    inst = generate("tsp", 30, 3)
    assert lkh.solve(inst, (0, 4)).routes == lkh.solve(inst, (0, 4)).routes


def test_cvrp_without_prefix(lkh):
    """LKH solves a CVRP from scratch with at least the vehicles its demand needs."""
    inst = generate("cvrp", 12, 1)
    sol = lkh.solve(inst)
    assert_valid_completion(inst, (0,), sol)
    assert len(sol.routes) >= inst.min_vehicles


def test_cvrp_prefix_is_refused_with_a_pointer(lkh):
    """A CVRP prefix is refused, saying LKH cannot fix one."""
    with pytest.raises(UnsupportedError, match="LKH cannot fix a CVRP prefix"):
        lkh.solve(generate("cvrp", 8, 1), (0, 3))


def test_asymmetric_and_time_window_problems_are_refused():
    """LKH refuses asymmetric matrices and time windows by name."""
    matrix = np.array([[0, 1, 5], [2, 0, 1], [1, 9, 0]], dtype=float)
    with pytest.raises(UnsupportedError, match="does not serve 'tsp'"):
        LkhSolver().solve(TSPInstance(travel_time=matrix))
    with pytest.raises(UnsupportedError, match="does not serve 'tsptw'"):
        LkhSolver().solve(generate("tsptw", 5, 0))


class _DyingSolver(LkhSolver):
    """Stands in for LKH rejecting its input: it ends the process."""

    def _solve(self, instance, prefix):
        os._exit(1)


def test_a_dying_solver_costs_one_error_not_the_process():
    """A solver child that dies is one SolveError; the next call starts a fresh child."""
    inst = generate("tsp", 6, 0)
    with IsolatedSolver(_DyingSolver()) as dying:
        with pytest.raises(SolveError, match="solver process died"):
            dying.solve(inst, (0, 2))
        dying.inner = LkhSolver()  # the next call starts a fresh child
        assert_valid_completion(inst, (0, 2), dying.solve(inst, (0, 2)))
    assert isinstance(dying, Solver)


@pytest.mark.parametrize("name", ["runs", "max_trials"])
def test_bad_lkh_options_are_named(name):
    """LKH runs and trials below 1 are refused by name."""
    with pytest.raises(UnsupportedError, match=f"LKH {name} must be a positive integer"):
        LkhSolver(**{name: 0})


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("move_type", 1),
        ("move_type", 2.5),
        ("move_type", "3"),
        ("vehicles", 0),
        ("vehicles", -2),
        ("vehicles", 2.5),
        ("max_trials", 10**12),
        ("initial_period", 10**12),
        ("initial_period", 0),
        ("scale", 0),
        ("seed", 2**40),
        ("runs", True),
        ("contract_prefix", "yes"),
        ("cvrp_patching", 1),
    ],
)
def test_an_option_lkh_would_die_on_is_refused(name, value):
    """Values LKH rejects end its whole process silently: each is refused first, by name."""
    with pytest.raises(UnsupportedError, match=f"LKH {name} must be .* got {value!r}"):
        LkhSolver(**{name: value})


@pytest.mark.parametrize(
    ("name", "value"), [("vehicles", 3), ("initial_period", None), ("move_type", 2), ("seed", 0)]
)
def test_an_option_in_range_is_taken(name, value):
    """The same fields accept their valid values (and null where null means LKH's own)."""
    assert getattr(LkhSolver(**{name: value}).options, name) == value


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"candidate_set": "nearest"},
            "candidate_set must be one of alpha, popmusic, got 'nearest'",
        ),
        ({"popmusic_solutions": 20}, r"popmusic_solutions \(20\) applies only with candidate_set"),
        ({"candidate_set": "popmusic", "popmusic_solutions": 0}, "popmusic_solutions must be"),
    ],
)
def test_a_bad_candidate_set_is_refused(options, message):
    """An unknown candidate rule, or POPMUSIC's tour count without it, is refused by name."""
    with pytest.raises(UnsupportedError, match=message):
        LkhSolver(**options)


def test_popmusic_candidates_reach_the_optimum_and_are_written_only_when_chosen():
    """POPMUSIC candidates find a small TSP's optimal completion; the default writes no line."""
    from rex.solvers.exact import ExactSolver
    from rex.solvers.lkh import _workdir

    instance = generate("tsp", 12, 3)
    optimum = ExactSolver().solve(instance, (0, 4)).scaled_objective
    popmusic = LkhSolver(candidate_set="popmusic", popmusic_solutions=20)
    assert popmusic.solve(instance, (0, 4)).scaled_objective == optimum
    params = open(os.path.join(_workdir(), "params.par")).read().splitlines()
    assert {"CANDIDATE_SET_TYPE = POPMUSIC", "POPMUSIC_SOLUTIONS = 20"} <= set(params)
    LkhSolver().solve(instance, (0, 4))
    params = open(os.path.join(_workdir(), "params.par")).read()
    assert "CANDIDATE_SET" not in params and "POPMUSIC" not in params


def test_a_prefix_lkh_breaks_is_completed_exactly():
    """CVRP-20 seed 52504: LKH broke a compared TSP's fixed edges; the labels now equal exact's."""
    from rex.annotate import annotate, make_annotator

    instance = generate("cvrp", 20, 52504)
    solution = make_solver("pyvrp", iterations=100).solve(instance)
    annotator = make_annotator("lkh")
    labels = annotate(instance, solution, annotator).labels
    assert annotator.solver.prefix_fallbacks >= 1
    assert labels == annotate(instance, solution, make_annotator("exact")).labels


def test_left_behind_workdirs_of_gone_processes_are_swept_after_an_hour(tmp_path):
    """A killed process's directory goes once an hour old; a fresh one, or a live pid's, stays."""
    import subprocess
    import time

    from rex.solvers.lkh import STALE_WORKDIR_SECONDS, sweep_stale_workdirs

    dead_pid = subprocess.Popen(["true"])  # its pid is free once it is reaped
    dead_pid.wait()
    old, fresh, live = (
        tmp_path / f"rex-lkh-{dead_pid.pid}-old",
        tmp_path / f"rex-lkh-{dead_pid.pid}-new",
        tmp_path / f"rex-lkh-{os.getpid()}-mine",
    )
    for directory in (old, fresh, live):
        directory.mkdir()
        (directory / "problem.txt").write_text("x")
    stale = time.time() - STALE_WORKDIR_SECONDS - 60
    for directory in (old, live):
        os.utime(directory / "problem.txt", (stale, stale))
        os.utime(directory, (stale, stale))
    (tmp_path / "someone-else").mkdir()
    assert sweep_stale_workdirs(str(tmp_path)) == [str(old)]
    assert not old.exists() and fresh.exists() and live.exists()
