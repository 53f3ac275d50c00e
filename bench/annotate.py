"""Annotator benchmark: seconds per route, fast path vs per-step, agreement with exact labels.

For TSPTW-20 and CVRP-20 (OR-Tools routes, 100 solutions) it times the
exact, LKH and OR-Tools annotators with both strategies, prints the speed-up
of each fast path over its per-step method measured in the same run, and
each annotator's label agreement (accuracy, macro-F1) with the exact labels.
The baseline is the paper's method: LKH, per step. Then it prints the class
ratio overall and per step at N = 20 for every problem (exact labels) next to
the paper's Table 2.

Usage: ``python bench/annotate.py [--routes 200] [--ortools-routes 50] [--ratio-routes 100]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rex.annotate import annotate, class_ratio_per_step, make_annotator
from rex.errors import SolveError
from rex.metrics import accuracy, macro_f1
from rex.problems import generate
from rex.problems.compared import CLASS_NAMES
from rex.solvers import OrToolsSolver

# paper Table 2, N = 20, in class order
PAPER_RATIOS = {
    "tsptw": (61.9, 38.1),
    "pctsp": (50.9, 49.1),
    "pctsptw": (43.8, 33.6, 22.6),
    "cvrp": (56.1, 43.9),
}


def routes_of(problem: str, count: int, customers: int = 20):
    """``count`` solved instances; an instance OR-Tools cannot solve is replaced by the next seed."""
    solver = OrToolsSolver(time_limit=None, solution_limit=100)
    out, seed, rejected = [], 20_000, 0
    while len(out) < count:
        inst = generate(problem, customers, seed)
        seed += 1
        try:
            out.append((inst, solver.solve(inst)))
        except SolveError:
            rejected += 1
    if rejected:
        print(f"  {problem}: {rejected} instance(s) without an OR-Tools route were replaced")
    return out


def run(annotator_name: str, strategy: str, data):
    annotator = make_annotator(annotator_name, strategy)
    started = time.perf_counter()
    labels = [annotate(inst, sol, annotator) for inst, sol in data]
    seconds = time.perf_counter() - started
    flat = np.concatenate([np.concatenate([np.asarray(r) for r in lab.labels]) for lab in labels])
    return seconds / len(data), flat, sum(lab.solves for lab in labels) / len(data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--routes", type=int, default=200)
    parser.add_argument("--ortools-routes", type=int, default=50)
    parser.add_argument("--ratio-routes", type=int, default=100)
    args = parser.parse_args()

    print("## Annotators on N = 20 (seconds per route; agreement with exact fast labels)")
    print(
        f"{'problem':8} {'annotator':9} {'strategy':9} {'routes':>6} {'s/route':>9} {'solves':>7} "
        f"{'x LKH per-step':>14} {'accuracy':>9} {'macro-F1':>9}"
    )
    for problem in ("tsptw", "cvrp"):
        data = routes_of(problem, args.routes)
        classes = len(CLASS_NAMES[problem])
        truth_seconds, truth, truth_solves = run("exact", "fast", data)
        baseline_seconds, _, _ = run("lkh", "per_step", data)
        rows = [("exact", "fast", len(data), truth_seconds, truth_solves, truth)]
        for name, strategy in [
            ("exact", "per_step"),
            ("lkh", "fast"),
            ("lkh", "per_step"),
            ("ortools", "fast"),
            ("ortools", "per_step"),
        ]:
            subset = data if name != "ortools" else data[: args.ortools_routes]
            seconds, labels, solves = run(name, strategy, subset)
            rows.append((name, strategy, len(subset), seconds, solves, labels))
        for name, strategy, count, seconds, solves, labels in rows:
            reference = truth[: labels.size]
            print(
                f"{problem:8} {name:9} {strategy:9} {count:>6} {seconds:9.4f} {solves:7.1f} "
                f"{baseline_seconds / seconds:14.2f} {100 * accuracy(reference, labels):9.2f} "
                f"{100 * macro_f1(reference, labels, classes):9.2f}"
            )
        fast = {(n, s): sec for n, s, _, sec, _, _ in rows}
        for name in ("exact", "lkh", "ortools"):
            print(
                f"  {problem} {name}: fast path {fast[(name, 'per_step')] / fast[(name, 'fast')]:.2f}x "
                "faster than its per-step method"
            )

    print(
        "\n## Class ratio at N = 20 (exact labels, OR-Tools routes) vs the paper's Table 2, percent"
    )
    for problem, paper in PAPER_RATIOS.items():
        data = routes_of(problem, args.ratio_routes)
        sequences = [seq for inst, sol in data for seq in annotate(inst, sol, "exact").labels]
        flat = np.concatenate([np.asarray(s) for s in sequences])
        ours = [100 * np.mean(flat == c) for c in range(len(paper))]
        names = CLASS_NAMES[problem]
        print(
            f"{problem:8} ours "
            + " : ".join(f"{v:5.1f}" for v in ours)
            + "   paper "
            + " : ".join(f"{v:5.1f}" for v in paper)
            + f"   ({' : '.join(names)})"
        )
        per_step = class_ratio_per_step(sequences, len(paper))
        steps = " ".join(f"{100 * row[0]:4.0f}" for row in per_step[:22])
        print(f"         share of class 0 ({names[0]}) by step 1..: {steps}")


if __name__ == "__main__":
    main()
