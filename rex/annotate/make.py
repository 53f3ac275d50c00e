"""Annotators by name, with their label rules and solver options."""

from __future__ import annotations

from rex.annotate.base import Annotator
from rex.annotate.exact import ExactAnnotator
from rex.annotate.heuristic import HeuristicAnnotator
from rex.errors import UnsupportedError, check_choice
from rex.solvers import OrToolsSolver, PyVrpSolver, make_solver

ANNOTATORS = ("exact", "lkh", "ortools", "concorde")


def check_annotator_name(name: str) -> None:
    """Raise :class:`UnsupportedError` naming ``name`` unless it is one of :data:`ANNOTATORS`."""
    check_choice(name, ANNOTATORS, "unknown annotator", UnsupportedError)


def make_annotator(
    name: str,
    strategy: str = "fast",
    *,
    kept_rule: str = "unserved",
    pctsptw_compared: str = "tsptw",
    tsptw_solver: dict | None = None,
    pctsp_solver: dict | None = None,
    best_known: bool = False,
    **solver_options,
) -> Annotator:
    """Build annotator ``name`` (``exact``, ``lkh``, ``ortools``, ``concorde``).

    For ``ortools`` the default is deterministic: 100 solutions, no time limit.
    ``kept_rule`` picks the CVRP kept set (:func:`kept_nodes`), ``pctsptw_compared``
    PCTSPTW's second compared problem (:func:`comparison`). ``tsptw_solver``: the
    :class:`~rex.solvers.PyVrpOptions` of a heuristic annotator's TSPTW solver (PCTSPTW's
    compared TSPTW; its defaults when None), ``pctsp_solver`` those of its PCTSP solver (the
    reference rule's compared PCTSP). ``best_known``: :class:`HeuristicAnnotator`'s option
    of that name. The other keywords are the solver's options.
    """
    check_annotator_name(name)  # the rules are checked by the annotator itself
    rules = {"kept_rule": kept_rule, "pctsptw_compared": pctsptw_compared}
    if name == "exact":
        for given, option in ((tsptw_solver, "tsptw_solver"), (pctsp_solver, "pctsp_solver")):
            if given is not None:
                raise UnsupportedError(f"the exact annotator takes no {option} options")
        if best_known:
            raise UnsupportedError("best_known is for heuristic annotators; exact labels need none")
        return ExactAnnotator(strategy, **rules, **solver_options)
    if name == "ortools":  # the deterministic preset unless told otherwise
        solver = OrToolsSolver.deterministic(**solver_options)
    else:
        solver = make_solver(name, **solver_options)
    tsptw = None if tsptw_solver is None else PyVrpSolver(**tsptw_solver)
    # the options override the annotator's default PCTSP solver's, not PyVRP's own defaults
    pctsp = None if pctsp_solver is None else PyVrpSolver(**{"iterations": 200, **pctsp_solver})
    return HeuristicAnnotator(
        solver, strategy, **rules, tsptw_solver=tsptw, pctsp_solver=pctsp, best_known=best_known
    )
