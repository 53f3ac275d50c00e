"""Solvers that finish a route from a fixed prefix: ``solve(instance, prefix) -> Solution``.

:data:`CAPABILITIES` says which solver serves which problem; :func:`make_solver`
builds one by name with its options.
"""

from __future__ import annotations

from rex.errors import UnsupportedError, check_choice
from rex.solvers.base import RawResult, Solution, Solver
from rex.solvers.concorde import ConcordeSolver, concorde_available
from rex.solvers.exact import ExactOptions, ExactSolver
from rex.solvers.exact_pctsp import ExactPCTSPOptions, ExactPCTSPSolver
from rex.solvers.exact_tsptw import ExactTSPTWSolver
from rex.solvers.isolated import IsolatedSolver
from rex.solvers.lkh import LkhOptions, LkhSolver
from rex.solvers.ortools_routing import OrToolsOptions, OrToolsSolver
from rex.solvers.pyvrp_solver import PyVrpOptions, PyVrpSolver

SOLVERS: dict[str, type[Solver]] = {
    "ortools": OrToolsSolver,
    "lkh": LkhSolver,
    "exact": ExactSolver,
    "exact_tsptw": ExactTSPTWSolver,
    "exact_pctsp": ExactPCTSPSolver,
    "concorde": ConcordeSolver,
    "pyvrp": PyVrpSolver,
}

#: solver name -> problems it serves (LKH and Concorde: symmetric distances only;
#: LKH CVRP: empty prefix only)
CAPABILITIES: dict[str, frozenset[str]] = {name: cls.problems for name, cls in SOLVERS.items()}


def make_solver(name: str, **options) -> Solver:
    """Build solver ``name`` (``ortools``, ``pyvrp``, ``lkh``, ``exact``, ``exact_tsptw``, ``exact_pctsp``, ``concorde``) with ``options``.

    Raises
    ------
    UnsupportedError
        For an unknown name, an unknown option, or Concorde without pyconcorde.
    """
    cls = SOLVERS[check_choice(name, sorted(SOLVERS), "unknown solver", UnsupportedError)]
    try:
        return cls(**options)
    except TypeError as exc:
        raise UnsupportedError(f"bad option for solver {name!r}: {exc}") from None


def solvers_for(problem: str) -> list[str]:
    """Names of the solvers that serve ``problem``."""
    return sorted(name for name, problems in CAPABILITIES.items() if problem in problems)


__all__ = [
    "CAPABILITIES",
    "SOLVERS",
    "ConcordeSolver",
    "ExactOptions",
    "ExactPCTSPOptions",
    "ExactPCTSPSolver",
    "ExactSolver",
    "ExactTSPTWSolver",
    "IsolatedSolver",
    "LkhOptions",
    "LkhSolver",
    "OrToolsOptions",
    "OrToolsSolver",
    "PyVrpOptions",
    "PyVrpSolver",
    "RawResult",
    "Solution",
    "Solver",
    "concorde_available",
    "make_solver",
    "solvers_for",
]
