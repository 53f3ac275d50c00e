"""Why PCTSPTW-50's label audit fails, and what an exact reference would cost.

Above 12 free customers the exact annotator solves PCTSPTW's compared TSPTW with PyVRP
(200 iterations), so its audit compares two heuristic answers. On the same routes this
prints the edge agreement of the dataset's labels (LKH on the contracted residual, as
``configs/data/pctsptw50.yaml``) with the audit's reference and with a reference at 10x
the iterations, and of the two references with each other, with the CPU seconds of each
labelling (the audit's reference is the baseline). Then, step by step along the first
routes, whether CP-SAT (``ExactTSPTWSolver``) proves the compared TSPTW optimal within
``--cpsat-seconds``: what an exact TSPTW reference for large residuals would cost.

Usage: ``python bench/pctsptw_audit.py [--instances 6] [--customers 50] [--cpsat-routes 2]
[--cpsat-seconds 10]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rex.annotate import ExactAnnotator, annotate, kept_nodes, make_annotator
from rex.errors import SolveError
from rex.problems import generate
from rex.problems.compared import compared_instance
from rex.solvers import PyVrpSolver
from rex.solvers.exact_tsptw import ExactTSPTWSolver

SEED = 10_000  # instances drawn apart from every dataset's seeds


def agreement(args) -> None:
    """Edge agreement of the labels with both references, and their CPU seconds."""
    annotators = {
        "labels (lkh)": make_annotator("lkh", contract_prefix=True),
        "audit reference (PyVRP 200 above 12 free)": ExactAnnotator(),
        "10x reference (PyVRP 2000 above 12 free)": ExactAnnotator(
            ortools=PyVrpSolver(iterations=2000)
        ),
    }
    labels = {name: [] for name in annotators}
    cpu = dict.fromkeys(annotators, 0.0)
    for index in range(args.instances):
        instance = generate("pctsptw", args.customers, SEED + index)
        routes = PyVrpSolver(iterations=500).solve(instance).routes
        for name, annotator in annotators.items():
            started = time.process_time()
            found = annotate(instance, routes, annotator).labels
            cpu[name] += time.process_time() - started
            labels[name].append(np.concatenate([np.asarray(r) for r in found]))
    flat = {name: np.concatenate(parts) for name, parts in labels.items()}
    names = list(annotators)
    print(f"{args.instances} PCTSPTW-{args.customers} routes, {flat[names[0]].size} edges")
    for a, b in ((0, 1), (0, 2), (1, 2)):
        share = np.mean(flat[names[a]] == flat[names[b]])
        print(f"  {names[a]} ~ {names[b]}: {100 * share:.2f} % of edges agree")
    base = cpu[names[1]]
    for name in names:
        print(f"  {name}: {cpu[name]:.1f} CPU-s ({cpu[name] / base:.2f}x the audit reference)")


def cpsat_proofs(args) -> None:
    """Whether CP-SAT proves each step's compared TSPTW optimal within the limit."""
    exact = ExactTSPTWSolver(max_free=args.customers, time_limit=args.cpsat_seconds)
    print(f"CP-SAT on the compared TSPTW, {args.cpsat_seconds:g} s per step:")
    for index in range(args.cpsat_routes):
        instance = generate("pctsptw", args.customers, SEED + index)
        routes = PyVrpSolver(iterations=500).solve(instance).routes
        route = routes[0]
        for step in range(1, len(route) - 1, 5):
            kept = kept_nodes(instance, routes, 0, step)
            local = {int(node): i for i, node in enumerate(kept)}
            prefix = tuple(local[v] for v in route[:step])
            started = time.process_time()
            try:
                proven = exact.solve(compared_instance(instance, kept, "tsptw"), prefix)
                verdict = "proven optimal" if proven.proven_optimal else "not proven"
            except SolveError:
                verdict = "not proven"
            free = len(kept) - len(set(prefix))
            print(f"  route {index} step {step:2d}: {free:2d} free customers, {verdict} "
                  f"({time.process_time() - started:.1f} CPU-s)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=6)
    parser.add_argument("--customers", type=int, default=50)
    parser.add_argument("--cpsat-routes", type=int, default=2)
    parser.add_argument("--cpsat-seconds", type=float, default=10.0)
    args = parser.parse_args()
    agreement(args)
    cpsat_proofs(args)


if __name__ == "__main__":
    main()
