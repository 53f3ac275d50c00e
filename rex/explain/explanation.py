"""Answer a why-not question: counterfactual route, intentions, representative values, comparison."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rex.annotate import annotate_visited, make_annotator
from rex.counterfactual import CounterfactualRoute, WhyNotQuestion, counterfactual
from rex.errors import RouteError
from rex.explain.values import Comparison, EdgeIntention, RouteValues, compare, route_values
from rex.problems.base import Routes, RoutingInstance
from rex.problems.compared import CLASS_NAMES
from rex.problems.coords_scale import in_unit_square
from rex.problems.prizes import prize_frame
from rex.solvers import ExactTSPTWSolver, OrToolsSolver, PyVrpSolver, Solution, Solver
from rex.solvers.chain import SolverChain


@dataclass(frozen=True)
class Explanation:
    """Everything a why-not answer shows.

    Attributes
    ----------
    question : WhyNotQuestion
    actual_routes, counterfactual_routes : routes
    counterfactual : CounterfactualRoute
        The solved counterfactual (its skipped customers, solver).
    actual, cf : RouteValues
        Representative values of both solutions around the explained edge.
    comparison : Comparison
        ``cf - actual``, signs stated in the field names.
    intention_source : str
        ``"classifier"`` or ``"annotator <name>"``: where the intentions came from.
    names : tuple of str or None
        Node names (e.g. the Kyoto destinations), else None.
    size_note : str or None
        Said when the classifier reads a route larger than the routes it was trained on.
    scale_note : str or None
        Said when the classifier reads coordinates moved and scaled into the unit square
        it was trained on (:mod:`rex.problems.coords_scale`).
    """

    instance: RoutingInstance
    question: WhyNotQuestion
    actual_routes: Routes
    counterfactual_routes: Routes
    counterfactual: CounterfactualRoute
    actual: RouteValues
    cf: RouteValues
    comparison: Comparison
    intention_source: str
    names: tuple[str, ...] | None = None
    size_note: str | None = None
    scale_note: str | None = None

    def name(self, node: int) -> str:
        """Display name of ``node``."""
        return self.names[node] if self.names else f"node {node}"


def _annotated(instance, routes, annotator) -> tuple[tuple[EdgeIntention, ...], ...]:
    """Annotator intentions; a route that skips customers is labelled on the nodes it visits."""
    names = CLASS_NAMES[instance.problem]
    labels = annotate_visited(instance, routes, annotator).labels
    return tuple(
        tuple(
            EdgeIntention(t + 1, r[t], r[t + 1], names[label])
            for t, label in enumerate(route_labels)
        )
        for r, route_labels in zip(routes, labels, strict=True)
    )


def _classified(instance, routes, classifier) -> tuple[tuple[EdgeIntention, ...], ...]:
    from rex.model import classify, examples_from_routes
    from rex.model.classifier import check_fits

    check_fits(classifier, instance.problem)
    names = CLASS_NAMES[instance.problem]
    example = examples_from_routes(instance, routes, join_vehicles=classifier.config.join_vehicles)
    found = classify(classifier, [example])[0]
    return tuple(
        tuple(
            EdgeIntention(t + 1, r[t], r[t + 1], names[int(p.argmax())], float(p.max()))
            for t, p in enumerate(probs)
        )
        for r, probs in zip(routes, found.probabilities, strict=True)
    )


def default_solver() -> SolverChain:
    """Exact TSPTW for small residuals (proves infeasibility at once), then PyVRP (TSPTW,
    CVRP and the prize problems: fast, and finds feasible TSPTW completions OR-Tools misses),
    then OR-Tools."""
    return SolverChain(
        [
            ExactTSPTWSolver(time_limit=10.0),
            PyVrpSolver(iterations=200),
            OrToolsSolver.deterministic(200),
        ]
    )


def explain(
    instance: RoutingInstance,
    solution: Solution | Sequence[Sequence[int]],
    question: WhyNotQuestion,
    *,
    solver: Solver | None = None,
    classifier=None,
    annotator: str = "exact",
    names: Sequence[str] | None = None,
    clock: Callable[[float], str] | None = None,
) -> Explanation:
    """Explain why the route takes its edge at ``question.step`` and not the alternative.

    Parameters
    ----------
    instance, solution
        The problem and the actual solution.
    question
        Vehicle, step and alternative node (checked against the route first:
        a question that is not possible at that step raises ``QuestionError``).
    solver
        Completes the counterfactual route (default: :func:`default_solver`).
    classifier
        A trained :class:`rex.model.EdgeClassifier`; its intentions (with
        probabilities) are used when given, else ``annotator``'s labels.
    annotator
        Annotator name used without a classifier (``exact``, ``lkh``, ``ortools``).
    names
        Node names for display.
    clock
        Formats a time of the instance as a clock time; with ``names``, a question the
        route cannot take is refused in stop names and clock times.
    """
    routes = solution.routes if isinstance(solution, Solution) else instance.check_routes(solution)
    violation = instance.evaluate(routes).violation
    if violation is not None and violation.constraint == "coverage":
        # a route that leaves out customers every route must visit is no solution to explain
        # (the annotator refuses it too); one that breaks a window or the load is explained
        raise RouteError(f"cannot explain this route: {violation.message}")
    cf = counterfactual(
        instance,
        routes,
        question,
        solver or default_solver(),
        # one solve per customer it could skip instead: exact when small, else PyVRP only
        # (OR-Tools spends its whole time limit proving an infeasible skip infeasible)
        defer_solver=SolverChain([ExactTSPTWSolver(time_limit=10.0), PyVrpSolver(iterations=200)]),
        names=names,  # a question the route cannot take is refused in the user's words
        clock=clock,
    )
    if classifier is not None:
        actual_intentions = _classified(instance, routes, classifier)
        cf_intentions = _classified(instance, cf.routes, classifier)
        source = "classifier"
    else:
        engine = make_annotator(annotator)
        actual_intentions = _annotated(instance, routes, engine)
        cf_intentions = _annotated(instance, cf.routes, engine)
        source = f"annotator {annotator}"
    actual = route_values(instance, routes, question.vehicle, question.step, actual_intentions)
    alternative = route_values(instance, cf.routes, question.vehicle, question.step, cf_intentions)
    return Explanation(
        instance=instance,
        question=question,
        actual_routes=routes,
        counterfactual_routes=cf.routes,
        counterfactual=cf,
        actual=actual,
        cf=alternative,
        comparison=compare(actual, alternative),
        intention_source=source,
        names=tuple(names) if names is not None else None,
        size_note=size_note(classifier, instance),
        scale_note=None if classifier is None else scale_note(instance),
    )


def size_note(classifier, instance: RoutingInstance) -> str | None:
    """The note for a classifier reading routes larger than its training routes, else None
    (also for no classifier, or one whose file does not record its training size).

    A classifier scores routes of any length, but how well it carries past the size it
    was trained on is measured, not assumed: the user is told, not stopped.
    """
    trained = getattr(classifier, "trained_customers", None)
    if trained is None or instance.customers <= trained:
        return None
    return (
        f"The classifier was trained on routes of {trained} customers; this instance has "
        f"{instance.customers}, so its intentions are read past the size it was trained on."
    )


def scale_note(instance: RoutingInstance) -> str | None:
    """The note for coordinates outside the unit square the classifier was trained on, which
    it reads moved and scaled into it, and for prizes in other units than its training's
    (:func:`rex.problems.prizes.prize_frame`); None when it reads everything unchanged."""
    notes = []
    coords = instance.coords
    if coords is not None and not in_unit_square(coords):
        width, height = coords.max(axis=0) - coords.min(axis=0)
        paid = " and its penalties by the same factor" if instance.has_prizes else ""
        notes.append(
            "The classifier was trained on coordinates in the unit square; this instance's "
            f"span {width:.4g} by {height:.4g}, so it read them moved and scaled into it (one "
            f"factor for both axes, shapes kept){paid}."
        )
    if instance.has_prizes and (prize := prize_frame(instance)[0]) != 1.0:
        notes.append(
            "The classifier was trained on a min_prize of at most 1; this instance asks for "
            f"{prize:.6g}, so it read every prize relative to it."
        )
    return " ".join(notes) or None
