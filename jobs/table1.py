"""Table 1 of one dataset: evaluate trained runs and annotators, write the table beside the paper's.

Usage::

    python jobs/table1.py --data data/tsptw20 --run runs/table1/tsptw20/ec_ce [--run ...] \
        --out results/table1/tsptw20 [baseline_limit=1000] [limit=N] [tracking=URI]

Without ``--run`` it scores the annotators only; ``--reuse-annotators DIR`` later
takes their rows from that evaluation (``OUT/evaluation`` of the first call), so
the slow baselines run once, beside training; ``--reuse-classifiers`` keeps the rows of
runs ``OUT/evaluation`` already scored (the same MLflow run id) and scores only the new ones.
Writes ``OUT/evaluation/`` (``jobs/evaluate.py``'s table.md, table.csv,
results.json), ``OUT/table1.md`` (:mod:`pipeline.table1.table`) and
``OUT/learning_curves.png`` (validation macro-F1 per epoch of every run, the
paper's test macro-F1 dashed) and ``OUT/runs/<run>/`` for every run (its
``run.json``, test metrics and curve: commit them; a later call on another
machine passes ``--run OUT/runs/<run> --reuse-classifiers`` to keep that run's
rows beside new runs, when its checkpoints and MLflow store are long gone).
A ``<!-- ... -->`` note at the top of an existing ``OUT/table1.md`` is kept.
Exit 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rex.errors import RexError
from rex.stopping import run_job


def main(argv=None) -> int:
    """Evaluate and write the table; exit 2 with one line on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory")
    parser.add_argument("--run", action="append", default=[], help="finished training run")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument(
        "--annotators",
        nargs="*",
        default=["lkh", "exact", "ortools", "concorde"],
        help="annotator baselines (default: lkh exact ortools concorde); each labels "
        "baseline_limit routes per split, which takes exact and OR-Tools up to half an hour on "
        "PCTSPTW-20: give the flag with no names to score the classifiers only",
    )
    parser.add_argument(
        "--reuse-annotators",
        metavar="EVALUATION",
        help="take the annotator rows from an earlier evaluation directory (they do not "
        "depend on the classifiers) instead of labelling again",
    )
    parser.add_argument(
        "--reuse-classifiers",
        action="store_true",
        help="keep the classifier rows of runs OUT/evaluation already scored (same run id) and "
        "score only the new runs; annotator rows come from --annotators or --reuse-annotators",
    )
    parser.add_argument("overrides", nargs="*", help="baseline_limit=N limit=N tracking=URI")
    args = parser.parse_intermixed_args(argv)
    # the new rows go to evaluation.new first: a stop leaves the table intact
    return run_job(
        "table1",
        lambda: _table(args),
        on_stop="the table is as it was, rerun the same command",
        errors=(RexError, ValueError),
    )


def _table(args) -> int:
    from pipeline.dataset.config import key_values, split_key_values
    from pipeline.dataset.shards import require_splits

    # the cheap checks of what was typed come first, then the data, then torch (seconds)
    args.annotators, swallowed = split_key_values(args.annotators)
    options = key_values(args.overrides + swallowed, ("baseline_limit", "limit", "tracking"))
    require_splits(args.data, ("test",))
    from pipeline.table1.table import build_table
    from pipeline.training.data import first_sample, sample_problem

    first = first_sample(Path(args.data) / "test")
    problem, customers = sample_problem(first)
    table, missing = build_table(
        problem,
        customers,
        args.data,
        args.run,
        args.out,
        annotators=args.annotators,
        reuse_annotators=args.reuse_annotators,
        reuse_classifiers=args.reuse_classifiers,
        baseline_limit=int(options.get("baseline_limit", 1000)),
        limit=int(options["limit"]) if "limit" in options else None,
        tracking=options.get("tracking"),
        cvrp_kept=first.cvrp_kept,
        pctsptw_compared=first.pctsptw_compared,
        progress=sys.stderr,
    )
    if missing:
        partial = len(missing) < len(args.run)
        print(
            f"table1: no learning curve on record for {', '.join(missing)} (no curve.json in "
            "its run record, and its MLflow store does not hold it): "
            + (
                "learning_curves.png is left as it was; learning_curves_partial.png has the others"
                if partial
                else "learning_curves.png is left as it was"
            ),
            file=sys.stderr,
        )
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
