"""Solver benchmark: time per solve for every solver x problem, and OR-Tools' quality by limit.

Prints two tables:

1. median and p90 seconds per solve for each solver x problem at N = 20 and
   50, with an empty prefix and a half-route prefix (the half of the
   solver's own route), plus the ratio of the median to the paper's
   baseline (OR-Tools, PATH_CHEAPEST_ARC + GUIDED_LOCAL_SEARCH, 5 s) measured
   in the same run on the same instances;
2. the objective gap to OR-Tools' own 5 s GLS result of OR-Tools at 0.1 / 0.5 /
   1 / 5 s time limits and at deterministic solution limits (20 / 100 / 500 /
   1000), and of PyVRP (TSPTW, CVRP, PCTSP, PCTSPTW) at 50 ... 1000 iterations, so dataset
   configs can choose a solver and a limit by evidence.

Usage: ``python bench/solvers.py [--instances 5] [--sizes 20 50] [--skip-gap]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from rex.errors import RexError
from rex.problems import generate
from rex.solvers import ExactSolver, LkhSolver, OrToolsSolver, PyVrpSolver

PROBLEMS = ("tsp", "tsptw", "pctsp", "pctsptw", "cvrp")
TIME_LIMITS = (0.1, 0.5, 1.0, 5.0)
SOLUTION_LIMITS = (20, 100, 500, 1000)
PYVRP_ITERATIONS = (50, 100, 200, 500, 1000)


def solvers_under_test():
    """(label, solver, problems) rows of the timing table."""
    return [
        ("ortools sol=100 locks", OrToolsSolver(time_limit=None, solution_limit=100), PROBLEMS),
        (
            "ortools sol=100 residual",
            OrToolsSolver(time_limit=None, solution_limit=100, prefix_mode="residual"),
            PROBLEMS,
        ),
        ("pyvrp it=100 residual", PyVrpSolver(iterations=100), tuple(sorted(PyVrpSolver.problems))),
        ("lkh", LkhSolver(), ("tsp", "cvrp")),
        ("exact", ExactSolver(), ("tsp",)),
    ]


def half_prefix(instance, route_solution) -> tuple[int, ...]:
    """The first half of a solution's flat route (an open prefix)."""
    flat = route_solution.flat
    prefix = flat[: max(1, len(flat) // 2)]
    if not instance.multi_vehicle and len(prefix) > 1 and prefix[-1] == 0:
        prefix = prefix[:-1]
    return prefix


def timed(solver, instance, prefix):
    started = time.perf_counter()
    solution = solver.solve(instance, prefix)
    return time.perf_counter() - started, solution


def summary(values):
    values = sorted(values)
    return statistics.median(values), float(np.percentile(values, 90))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 50])
    parser.add_argument("--skip-gap", action="store_true", help="skip the slow time-limit study")
    args = parser.parse_args()

    reference = OrToolsSolver(time_limit=5.0)  # the paper's setting
    rows, gap_rows = [], []
    for customers in args.sizes:
        for problem in PROBLEMS:
            instances = [generate(problem, customers, 1000 + s) for s in range(args.instances)]
            base = [OrToolsSolver(time_limit=None, solution_limit=100).solve(i) for i in instances]
            prefixes = {
                "empty": [(0,)] * len(instances),
                "half": [half_prefix(i, b) for i, b in zip(instances, base, strict=True)],
            }
            # the paper's baseline, same instances, same run
            baseline = {}
            reference_objective = []
            for kind, pre in prefixes.items():
                runs = [timed(reference, i, p) for i, p in zip(instances, pre, strict=True)]
                baseline[kind] = statistics.median(t for t, _ in runs)
                if kind == "empty":
                    reference_objective = [s.scaled_objective for _, s in runs]
                rows.append(
                    (
                        customers,
                        problem,
                        "ortools GLS 5 s (paper)",
                        kind,
                        *summary([t for t, _ in runs]),
                        1.0,
                    )
                )
            for label, solver, served in solvers_under_test():
                if problem not in served:
                    continue
                for kind, pre in prefixes.items():
                    if label == "lkh" and problem == "cvrp" and kind == "half":
                        continue  # LKH cannot fix a CVRP prefix
                    try:
                        times = [
                            timed(solver, i, p)[0] for i, p in zip(instances, pre, strict=True)
                        ]
                    except RexError as exc:
                        print(f"  {label} {problem}-{customers} {kind}: {exc}")
                        continue
                    median, p90 = summary(times)
                    rows.append(
                        (customers, problem, label, kind, median, p90, median / baseline[kind])
                    )
            if args.skip_gap:
                continue
            limits = [("time", t) for t in TIME_LIMITS[:-1]] + [
                ("solutions", s) for s in SOLUTION_LIMITS
            ]
            if problem in PyVrpSolver.problems:
                limits += [("pyvrp iterations", k) for k in PYVRP_ITERATIONS]
            for kind, value in limits:
                if kind == "pyvrp iterations":
                    solver = PyVrpSolver(iterations=value)
                elif kind == "time":
                    solver = OrToolsSolver(time_limit=value)
                else:
                    solver = OrToolsSolver(time_limit=None, solution_limit=value)
                gaps, times = [], []
                for inst, ref in zip(instances, reference_objective, strict=True):
                    try:
                        seconds, sol = timed(solver, inst, (0,))
                    except RexError as exc:
                        print(f"  failed: {kind}={value} {problem}-{customers}: {exc}", flush=True)
                        continue
                    gaps.append(100.0 * (sol.scaled_objective - ref) / ref)
                    times.append(seconds)
                gap_rows.append(
                    (
                        customers,
                        problem,
                        f"{kind}={value}",
                        statistics.mean(gaps),
                        max(gaps),
                        statistics.median(times),
                    )
                )
            gap_rows.append((customers, problem, "time=5.0 (reference)", 0.0, 0.0, 5.0))

    print("\n## Seconds per solve (median, p90) and median ratio to the paper's OR-Tools 5 s GLS")
    print(
        f"{'N':>3} {'problem':8} {'solver':26} {'prefix':6} {'median':>9} {'p90':>9} {'x paper':>9}"
    )
    for customers, problem, label, kind, median, p90, ratio in rows:
        print(
            f"{customers:>3} {problem:8} {label:26} {kind:6} {median:9.4f} {p90:9.4f} {ratio:9.4f}"
        )
    if gap_rows:
        print("\n## Objective gap to OR-Tools' 5 s GLS result (empty prefix), percent")
        print(f"{'N':>3} {'problem':8} {'limit':22} {'mean gap':>9} {'max gap':>9} {'median s':>9}")
        for customers, problem, limit, mean_gap, max_gap, seconds in gap_rows:
            print(
                f"{customers:>3} {problem:8} {limit:22} {mean_gap:9.3f} {max_gap:9.3f} {seconds:9.4f}"
            )


if __name__ == "__main__":
    main()
