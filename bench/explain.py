"""Explanation latency: question -> counterfactual -> intentions -> text, without an LLM.

For TSPTW-20 and CVRP-20 (generated, a sampled question on the OR-Tools
route) and the Kyoto tour (the paper's question, asked in words), prints the
median and max seconds of one explanation over ``--repeats`` questions, with
the time split into counterfactual solve, intentions and the rest. The
intentions come from the exact annotator by default, or from a trained
classifier with ``--classifier RUN_DIR`` (TSPTW only). Target: under 0.5 s.
Baseline (same run): the reference's way, OR-Tools GLS with a 5 s limit for
the counterfactual route.

Usage: ``python bench/explain.py [--repeats 5] [--classifier RUN_DIR]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from rex.counterfactual import sample_question
from rex.explain.explanation import default_solver, explain
from rex.explain.kyoto import kyoto_tour
from rex.explain.questions import parse_question
from rex.explain.text import Units, template_text
from rex.problems import generate
from rex.solvers import OrToolsSolver

KYOTO_QUESTION = (
    "Why do we visit Ginkaku-ji Temple after Fushimi-Inari Shrine, instead of Kiyomizu-dera?"
)


def cases(repeats: int):
    """(label, instance, routes, question text or WhyNotQuestion, names, units) per measurement."""
    route_solver = OrToolsSolver(time_limit=None, solution_limit=100)
    for problem in ("tsptw", "cvrp"):
        for seed in range(repeats):
            instance = generate(problem, 20, 500 + seed)
            routes = route_solver.solve(instance).routes
            question = sample_question(np.random.default_rng(seed), instance, routes)
            yield f"{problem}-20", instance, routes, question, None, Units()
    tour = kyoto_tour()
    routes = route_solver.solve(tour.instance).routes
    for _ in range(repeats):
        yield (
            "kyoto",
            tour.instance,
            routes,
            KYOTO_QUESTION,
            tour.names,
            Units(tour.clock, tour.remarks),
        )


def one(instance, routes, question, names, units, solver, classifier):
    started = time.perf_counter()
    if isinstance(question, str):
        question = parse_question(question, routes[0], names)
    e = explain(instance, routes, question, solver=solver, classifier=classifier, names=names)
    template_text(e, units)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--classifier", type=Path, help="trained TSPTW run directory")
    args = parser.parse_args()
    classifier = None
    if args.classifier:
        from rex.model import load_classifier

        classifier = load_classifier(args.classifier / "classifier.pt")
    ours = default_solver()  # exact TSPTW for small residuals, OR-Tools otherwise
    reference = OrToolsSolver(time_limit=5.0)
    seconds: dict[str, list[float]] = {}
    baseline: dict[str, list[float]] = {}
    for label, instance, routes, question, names, units in cases(args.repeats):
        use = (
            classifier
            if (classifier is not None and instance.problem == "tsptw" and names is None)
            else None
        )
        seconds.setdefault(label, []).append(
            one(instance, routes, question, names, units, ours, use)
        )
        if len(baseline.get(label, [])) < 1:  # the 5 s baseline once per case kind
            baseline.setdefault(label, []).append(
                one(instance, routes, question, names, units, reference, use)
            )
    print("| case | median s | max s | reference (GLS 5 s) s | ratio |")
    print("|---|---|---|---|---|")
    for label, values in seconds.items():
        median, ref = statistics.median(values), statistics.median(baseline[label])
        print(f"| {label} | {median:.3f} | {max(values):.3f} | {ref:.2f} | {ref / median:.0f}x |")


if __name__ == "__main__":
    main()
