"""Route-solver settings of a dataset config, routes only: CPU per route and the gap to one reference.

``bench/dataset_cost.py`` prices a whole dataset (routes, labels, counterfactuals, audit);
a lever that acts on the route solver alone needs only the routes, on more instances for
the same CPU. Every setting solves the same instances of the config (its seeds), and every
gap is measured against one fixed reference, PyVRP at ``--reference-iterations`` over its
full neighbourhood, solved once per instance.

Usage: ``python bench/route_levers.py --config configs/data/cvrp50.yaml [--instances 60]
[--reference-iterations 5000] --candidate 'patience=200' --candidate 'iterations=300 patience=150'``
(each candidate: ``route_solver.options`` fields, space-separated ``key=value``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from dataset_cost import reference_solver  # bench/, beside this script

from pipeline.dataset.config import load_config
from rex.errors import RexError
from rex.problems import generate
from rex.solvers import make_solver


def candidate_options(config_path: str, text: str) -> dict:
    """``'patience=200 iterations=300'``: the config's route options with these fields set,
    read and checked by the config loader as ``route_solver.options.*`` overrides."""
    for item in text.split():
        if "=" not in item or item.startswith("="):
            raise SystemExit(f"a candidate is key=value pairs, got {item!r} in {text!r}")
    overrides = [f"route_solver.options.{item}" for item in text.split()]
    return dict(load_config(config_path, overrides).route_solver.options)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="dataset config YAML")
    parser.add_argument("--instances", type=int, default=60)
    parser.add_argument("--reference-iterations", type=int, default=5000)
    parser.add_argument("--candidate", action="append", default=[], metavar="OPTIONS")
    args = parser.parse_args()
    config = load_config(args.config, [])
    if config.route_solver.name != "pyvrp":
        raise SystemExit(
            f"{args.config}: its route solver is {config.route_solver.name!r}, not pyvrp"
        )
    shipped = dict(config.route_solver.options)
    instances = [
        generate(config.problem, config.customers, config.seed + i) for i in range(args.instances)
    ]
    # every setting is built (and its options checked) before the long reference solves
    try:
        settings = [("shipped", make_solver("pyvrp", **shipped))]
        for text in args.candidate:
            settings.append((text, make_solver("pyvrp", **candidate_options(args.config, text))))
    except RexError as exc:
        raise SystemExit(f"route_levers: {exc}") from None
    reference = reference_solver(shipped, args.reference_iterations)
    started = time.process_time()
    best = np.array([reference.solve(x).scaled_objective for x in instances], dtype=float)
    print(
        f"{args.config}: {args.instances} instances (seeds {config.seed}..), reference PyVRP "
        f"{args.reference_iterations} iterations, full neighbourhood "
        f"({(time.process_time() - started) / args.instances:.2f} CPU-s per route)",
        flush=True,
    )
    baseline = None
    for name, solver in settings:
        started = time.process_time()
        values = [solver.solve(x).scaled_objective for x in instances]
        cpu = (time.process_time() - started) / args.instances
        gaps = np.array(values) / best - 1
        baseline = cpu if baseline is None else baseline
        print(
            f"  {name:32s} {cpu:.3f} CPU-s/route ({baseline / cpu:.2f}x the shipped speed)  "
            f"gap {100 * gaps.mean():+.3f} % (worst {100 * gaps.max():+.2f} %)",
            flush=True,
        )


if __name__ == "__main__":
    main()
