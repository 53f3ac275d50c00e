"""The main job: build an annotated route dataset.

Today it generates instances of one problem, solves each with the chosen
solver, labels every edge with the annotator and prints one JSON line per
instance; later issues grow it into the Ray pipeline that writes WebDataset
shards. Run it
plainly (``python jobs/annotate.py``) on this machine, or on a cluster with
``ray job submit -- python jobs/annotate.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from rex.annotate import ANNOTATORS, CLASS_NAMES, annotate, make_annotator
from rex.errors import RexError
from rex.problems import generate
from rex.solvers import make_solver


def main(argv=None) -> int:
    """Solve ``--instances`` generated instances and print their routes as JSON lines."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="tsptw", choices=sorted(CLASS_NAMES))
    parser.add_argument("--customers", type=int, default=20)
    parser.add_argument("--instances", type=int, default=4)
    parser.add_argument("--seed", type=int, default=1234, help="seed of the first instance")
    parser.add_argument("--solver", default="ortools")
    parser.add_argument("--solution-limit", type=int, default=100)
    parser.add_argument("--annotator", default="exact", choices=ANNOTATORS)
    args = parser.parse_args(argv)
    try:
        options = (
            {"time_limit": None, "solution_limit": args.solution_limit}
            if args.solver == "ortools"
            else {}
        )
        solver = make_solver(args.solver, **options)
        annotator = make_annotator(args.annotator)
        started = time.perf_counter()
        for i in range(args.instances):
            seed = args.seed + i
            instance = generate(args.problem, args.customers, seed)
            solution = solver.solve(instance)
            evaluation = instance.evaluate(solution.routes)
            labels = annotate(instance, solution, annotator, instance_id=f"seed {seed}")
            print(
                json.dumps(
                    {
                        "problem": args.problem,
                        "customers": args.customers,
                        "seed": seed,
                        "solver": solution.solver,
                        "routes": [list(r) for r in solution.routes],
                        "objective": round(evaluation.objective, 6),
                        "feasible": evaluation.feasible,
                        "seconds": round(solution.seconds, 4),
                        "class_names": list(labels.class_names),
                        "labels": [list(x) for x in labels.labels],
                        "annotation_seconds": round(labels.seconds, 4),
                    }
                )
            )
        print(
            f"solved and annotated {args.instances} {args.problem}-{args.customers} instances "
            f"({args.solver}, {args.annotator}) in {time.perf_counter() - started:.2f} s",
            file=sys.stderr,
        )
    except RexError as exc:
        print(f"annotate: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
