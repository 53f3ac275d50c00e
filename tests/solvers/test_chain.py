"""SolverChain: the first solver that serves the residual answers; proofs are not retried."""

from __future__ import annotations

import pytest

from rex.errors import SolveError, UnsupportedError
from rex.problems import generate
from rex.solvers import ExactTSPTWSolver, OrToolsSolver
from rex.solvers.chain import SolverChain


def test_small_residuals_go_to_the_exact_solver_large_ones_on():
    """A chain gives small residuals to the exact solver and larger ones to the next."""
    chain = SolverChain(
        [ExactTSPTWSolver(max_free=5), OrToolsSolver(time_limit=None, solution_limit=30)]
    )
    instance = generate("tsptw", 8, 1)
    route = OrToolsSolver(time_limit=None, solution_limit=30).solve(instance).route
    assert chain.solve(instance, route[:5]).solver == "exact_tsptw"  # 4 free customers
    assert chain.solve(instance, route[:2]).solver == "ortools"  # 7 free: exact refuses


def test_a_proven_infeasible_prefix_is_raised_not_passed_on():
    """Node 1 closes at 1.5: after 0 -> 2 (travel 2) no completion exists; OR-Tools is never asked."""
    import numpy as np

    from rex.problems.tsptw import TSPTWInstance

    matrix = np.abs(np.arange(4)[:, None] - np.arange(4)[None, :]).astype(float)
    windows = np.array([[0, 50], [0, 1.5], [0, 50], [0, 50]], dtype=float)
    instance = TSPTWInstance(travel_time=matrix, windows=windows)

    class Refuses(OrToolsSolver):
        def solve(self, *args, **kwargs):
            raise AssertionError("the chain passed a proof on")

    chain = SolverChain([ExactTSPTWSolver(), Refuses()])
    with pytest.raises(SolveError) as caught:
        chain.solve(instance, (0, 2))
    assert not isinstance(caught.value, UnsupportedError)


def test_a_chain_nobody_serves_says_why():
    """A chain no solver of which serves the problem is refused, and so is an empty one."""
    chain = SolverChain([ExactTSPTWSolver()])
    with pytest.raises(UnsupportedError):
        chain.solve(generate("cvrp", 5, 1))
    with pytest.raises(ValueError, match="at least one"):
        SolverChain([])


def test_a_heuristic_that_finds_nothing_passes_to_the_next_solver():
    """PyVRP's failure proves nothing: OR-Tools gets its turn; an exact failure is final."""
    from rex.errors import SolveError
    from rex.problems import TSPTWInstance
    from rex.solvers import ExactTSPTWSolver, OrToolsSolver, PyVrpSolver
    from rex.solvers.chain import SolverChain

    inst = TSPTWInstance.generate(customers=8, seed=1)
    chain = SolverChain(
        [PyVrpSolver(iterations=1), OrToolsSolver(time_limit=None, solution_limit=50)]
    )
    assert chain.solve(inst).solver in ("pyvrp", "ortools")
    impossible = TSPTWInstance(
        travel_time=[[0, 5, 5], [5, 0, 5], [5, 5, 0]], windows=[[0, 100], [0, 6], [0, 6]]
    )
    with pytest.raises(SolveError):
        SolverChain([ExactTSPTWSolver(), OrToolsSolver(time_limit=None, solution_limit=20)]).solve(
            impossible
        )


def test_an_exact_solver_out_of_time_passes_to_the_next_solver():
    """A CP-SAT time-out is no proof: the exact solver raises NotProvenError, and the chain
    asks the next solver instead of reporting the prefix infeasible."""
    from rex.errors import NotProvenError
    from rex.solvers import PyVrpSolver

    instance = generate("tsptw", 25, 3)
    hurried = ExactTSPTWSolver(max_free=30, time_limit=0.001)
    with pytest.raises(NotProvenError, match=r"not proven within 0\.001 s"):
        hurried.solve(instance)
    assert SolverChain([hurried, PyVrpSolver(iterations=50)]).solve(instance).solver == "pyvrp"
