"""Label a solution's every edge with an annotator (the entry point)."""

from __future__ import annotations

import time
from collections.abc import Sequence

from rex.annotate.base import Annotator
from rex.annotate.labels import AnnotationError, EdgeLabels
from rex.annotate.make import make_annotator
from rex.errors import RouteError, SolveError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.problems.compared import CLASS_NAMES, comparison
from rex.solvers import Solution


def annotate(
    instance: RoutingInstance,
    solution: Solution | Sequence[Sequence[int]],
    annotator: Annotator | str = "exact",
    *,
    strategy: str | None = None,
    instance_id: str | None = None,
) -> EdgeLabels:
    """Label every edge of every vehicle route of ``solution``.

    Parameters
    ----------
    instance : RoutingInstance
        A TSPTW, PCTSP, PCTSPTW or CVRP instance.
    solution : Solution or sequence of routes
        A feasible solution of ``instance``.
    annotator : Annotator or str
        An annotator or its name (``exact``, ``lkh``, ``ortools``, ``concorde``).
    strategy : {"fast", "per_step"}, optional
        Overrides the annotator's strategy when given with a name.
    instance_id : str, optional
        Named in errors (e.g. the dataset seed).

    Returns
    -------
    EdgeLabels

    Raises
    ------
    AnnotationError
        When a compared problem cannot be solved (names the step).
    RouteError
        When the solution is malformed; infeasible solutions are refused too.
    """
    if instance.problem not in CLASS_NAMES:
        raise UnsupportedError(
            f"cannot annotate {instance.problem!r}; annotatable problems: {sorted(CLASS_NAMES)}"
        )
    if isinstance(annotator, str):
        annotator = make_annotator(annotator, strategy or "fast")
    routes = solution.routes if isinstance(solution, Solution) else instance.check_routes(solution)
    evaluation = instance.evaluate(routes)
    if not evaluation.feasible:
        raise RouteError(f"cannot annotate an infeasible solution: {evaluation.violation.message}")
    compared = comparison(instance.problem, annotator.pctsptw_compared)
    started, solves_before = time.perf_counter(), annotator.solves
    labels = []
    for vehicle in range(len(routes)):
        try:
            labels.append(annotator.label_route(instance, routes, vehicle, compared))
        except (SolveError, UnsupportedError) as exc:
            where = (
                f"instance {instance_id}"
                if instance_id is not None
                else f"{instance.problem}-{instance.customers} instance"
            )
            raise AnnotationError(
                f"{where}, vehicle {vehicle}, step {annotator.step}: {annotator.name} failed: {exc}"
            ) from exc
    return EdgeLabels(
        problem=instance.problem,
        class_names=CLASS_NAMES[instance.problem],
        labels=tuple(labels),
        annotator=annotator.name,
        strategy=annotator.strategy,
        solves=annotator.solves - solves_before,
        seconds=time.perf_counter() - started,
    )


def annotate_visited(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    annotator: Annotator | str = "exact",
    *,
    instance_id: str | None = None,
) -> EdgeLabels:
    """Label ``routes`` on the nodes they visit (a best-effort route that skips customers).

    Where every customer must be visited, a route that skips some is
    labelled on the instance restricted to the visited nodes.
    """
    visited = sorted({int(v) for r in routes for v in r})
    if not instance.visits_all or len(visited) == instance.num_nodes:
        return annotate(instance, routes, annotator, instance_id=instance_id)
    local = {v: i for i, v in enumerate(visited)}
    return annotate(
        instance.subset(visited),
        [[local[int(v)] for v in r] for r in routes],
        annotator,
        instance_id=instance_id,
    )
