"""The solver registry and capability table."""

from __future__ import annotations

import pytest

from rex.errors import UnsupportedError
from rex.problems import PROBLEMS
from rex.solvers import CAPABILITIES, concorde_available, make_solver, solvers_for


def test_every_problem_has_ortools():
    """The registry lists each problem's solvers, OR-Tools for every one."""
    for problem in PROBLEMS:
        assert "ortools" in solvers_for(problem)
    assert solvers_for("tsp") == ["concorde", "exact", "lkh", "ortools"]
    assert CAPABILITIES["lkh"] == {"tsp", "cvrp"}
    assert solvers_for("tsptw") == ["exact_tsptw", "ortools", "pyvrp"]
    assert solvers_for("cvrp") == ["lkh", "ortools", "pyvrp"]


def test_unknown_solver_and_option_are_named():
    """An unknown solver lists the known ones; an unknown option names the solver."""
    with pytest.raises(UnsupportedError, match=r"unknown solver 'gurobi'.*'ortools'"):
        make_solver("gurobi")
    with pytest.raises(UnsupportedError, match="bad option for solver 'lkh'"):
        make_solver("lkh", colour=1)


@pytest.mark.skipif(concorde_available(), reason="pyconcorde is installed")
def test_concorde_without_pyconcorde_names_the_extra():
    """Concorde without pyconcorde names the extra to install."""
    with pytest.raises(UnsupportedError, match=r"pyconcorde.*rex\[concorde\]"):
        make_solver("concorde")


def test_chains_and_isolated_solvers_are_solvers_like_the_others():
    """One interface: every adapter, a chain and an isolated solver satisfy SolverProtocol."""
    from rex.problems import TSPInstance
    from rex.solvers import IsolatedSolver, LkhSolver, OrToolsSolver, PyVrpSolver
    from rex.solvers.base import Solver, SolverProtocol
    from rex.solvers.chain import SolverChain

    chain = SolverChain([PyVrpSolver(), OrToolsSolver.deterministic(30)])
    with IsolatedSolver(LkhSolver()) as isolated:
        for solver in (chain, isolated, OrToolsSolver(), PyVrpSolver()):
            assert isinstance(solver, SolverProtocol) and isinstance(solver, Solver)
        inst = TSPInstance.generate(customers=8, seed=2)
        assert isolated.solve(inst, (0, 3)).route[:2] == (0, 3)  # validated, solved in a child
    assert chain.problems == {"tsp", "tsptw", "pctsp", "pctsptw", "cvrp"}
    assert chain.visits_most and not PyVrpSolver.visits_most and OrToolsSolver.visits_most


def test_best_effort_is_a_declared_capability():
    """A solver without best-effort completion says it cannot visit as many as possible."""
    from rex.problems import TSPTWInstance
    from rex.solvers import PyVrpSolver

    inst = TSPTWInstance.generate(customers=6, seed=1)
    with pytest.raises(UnsupportedError, match="cannot visit-as-many-as-possible"):
        PyVrpSolver().solve_visiting_most(inst)
