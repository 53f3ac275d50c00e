"""The solver registry and capability table."""

from __future__ import annotations

import pytest

from rex.errors import UnsupportedError
from rex.problems import PROBLEMS
from rex.solvers import CAPABILITIES, concorde_available, make_solver, solvers_for


def test_every_problem_has_ortools():
    for problem in PROBLEMS:
        assert "ortools" in solvers_for(problem)
    assert solvers_for("tsp") == ["concorde", "exact", "lkh", "ortools"]
    assert CAPABILITIES["lkh"] == {"tsp", "cvrp"}
    assert solvers_for("tsptw") == ["exact_tsptw", "ortools", "pyvrp"]
    assert solvers_for("cvrp") == ["lkh", "ortools", "pyvrp"]


def test_unknown_solver_and_option_are_named():
    with pytest.raises(UnsupportedError, match=r"unknown solver 'gurobi'.*'ortools'"):
        make_solver("gurobi")
    with pytest.raises(UnsupportedError, match="bad option for solver 'lkh'"):
        make_solver("lkh", colour=1)


@pytest.mark.skipif(concorde_available(), reason="pyconcorde is installed")
def test_concorde_without_pyconcorde_names_the_extra():
    with pytest.raises(UnsupportedError, match=r"pyconcorde.*rex\[concorde\]"):
        make_solver("concorde")
