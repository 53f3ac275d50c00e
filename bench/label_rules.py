"""Class ratios under rex's label rules and the reference code's, next to the paper's Table 2.

Two problems whose labels the reference code makes differently from rex:

- CVRP: rex's compared TSP leaves out the customers earlier vehicles served
  (``cvrp_kept="unserved"``); the reference keeps every customer that still fits
  (``cvrp_kept="reference"``). Both are rex annotators (LKH labels).
- PCTSPTW: rex compares with the TSP, then the TSPTW (the paper's text,
  ``pctsptw_compared="tsptw"``); the reference code with the TSP, then the PCTSP over
  the time-reachable nodes, windows removed (``pctsptw_compared="pctsp"``). Both are rex
  annotators (LKH for the TSP; PyVRP for the TSPTW and the PCTSP). Under both rules rex
  numbers the classes route_length : time_window : prize_penalty (the code's class 1,
  "agrees with the PCTSP", is rex's prize_penalty).

The baseline of each line is rex's rule, measured on the same routes in the same run.

Usage: ``python bench/label_rules.py [--instances 150] [--customers 20]``
"""

from __future__ import annotations

import argparse

import numpy as np

from rex.annotate import annotate, make_annotator
from rex.problems import generate
from rex.solvers import PyVrpSolver

# paper Table 2, by problem and N
PAPER = {
    ("cvrp", 20): (56.1, 43.9),
    ("cvrp", 50): (48.3, 51.7),
    ("pctsptw", 20): (43.8, 33.6, 22.6),
    ("pctsptw", 50): (47.5, 35.7, 16.8),
}


def paper(problem: str, customers: int) -> str:
    """The paper's ratio for ``problem`` at ``customers``, or a dash where it has none."""
    ratio = PAPER.get((problem, customers))
    return " : ".join(map(str, ratio)) if ratio else "—"


def ratio(labels: np.ndarray, classes: int) -> str:
    """``a : b : ...`` percentages of each class."""
    return " : ".join(f"{100 * np.mean(labels == c):.1f}" for c in range(classes))


def flat(labels) -> np.ndarray:
    return np.concatenate([np.asarray(route) for route in labels.labels])


def cvrp_rules(data) -> tuple[np.ndarray, np.ndarray]:
    """LKH labels of every route under the two kept rules."""
    ours = [flat(annotate(i, s, make_annotator("lkh"))) for i, s in data]
    reference = [
        flat(annotate(i, s, make_annotator("lkh", kept_rule="reference"))) for i, s in data
    ]
    return np.concatenate(ours), np.concatenate(reference)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=150)
    parser.add_argument("--customers", type=int, default=20)
    args = parser.parse_args()
    routes = PyVrpSolver(iterations=100)
    n = args.instances

    cvrp = [
        (i, routes.solve(i))
        for i in (generate("cvrp", args.customers, 40_000 + s) for s in range(n))
    ]
    ours, reference = cvrp_rules(cvrp)
    print(
        f"## CVRP-{args.customers}: {n} PyVRP routes, {ours.size} edges (route_length : capacity)"
    )
    print(f"rex (earlier vehicles' customers left out)   {ratio(ours, 2)}")
    print(f"reference (every customer that still fits)   {ratio(reference, 2)}")
    print(f"paper Table 2                                {paper('cvrp', args.customers)}")
    moved = np.mean(ours != reference)
    print(f"labels that differ between the rules: {100 * moved:.1f} % of edges\n")

    ours, reference = [], []
    for seed in range(n):
        instance = generate("pctsptw", args.customers, 45_000 + seed)
        solution = routes.solve(instance)
        ours.extend(flat(annotate(instance, solution, make_annotator("lkh"))))
        pctsp = make_annotator("lkh", pctsptw_compared="pctsp")
        reference.extend(flat(annotate(instance, solution, pctsp)))
    ours, reference = np.asarray(ours), np.asarray(reference)
    print(f"## PCTSPTW-{args.customers}: {n} PyVRP routes, {ours.size} edges")
    print(f"rex (TSP, then TSPTW: route_length : time_window : prize_penalty)  {ratio(ours, 3)}")
    print(
        f"reference (TSP, then PCTSP: route_length : neither : agrees with PCTSP)  {ratio(reference, 3)}"
    )
    print(f"paper Table 2 (route_length : time_window : prize)  {paper('pctsptw', args.customers)}")
    print(
        f"labels that differ between the rules: {100 * np.mean(ours != reference):.1f} % of edges"
    )


if __name__ == "__main__":
    main()
