"""Table 1 of one dataset: evaluate trained runs and annotators, write the table beside the paper's.

Usage::

    python jobs/table1.py --data data/tsptw20 --run runs/table1/tsptw20/ec_ce [--run ...] \
        --out results/table1/tsptw20 [baseline_limit=1000] [limit=N] [tracking=URI]

Without ``--run`` it scores the annotators only; ``--reuse-annotators DIR`` later
takes their rows from that evaluation (``OUT/evaluation`` of the first call), so
the slow baselines run once, beside training; ``--reuse-classifiers`` keeps the rows of
runs ``OUT/evaluation`` already scored (the same MLflow run id) and scores only the new ones.
Writes ``OUT/evaluation/`` (``jobs/evaluate.py``'s table.md, table.csv,
results.json), ``OUT/table1.md`` (:mod:`pipeline.table1`) and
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


def kept_header(path: Path) -> str:
    """The ``<!-- ... -->`` block a user put at the top of an earlier table (how it was made):
    a rewrite of the table keeps it."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return ""
    if not text.startswith("<!--") or "-->" not in text:
        return ""
    return text[: text.index("-->") + 3] + "\n"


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
    try:
        from pipeline.config import key_values, split_key_values
        from pipeline.evaluation import _atomic_write, evaluate, row_names, table_title
        from pipeline.paper import paper_f1
        from pipeline.routes_data import first_sample, sample_problem
        from pipeline.table1 import (
            merge_evaluation,
            read_rows,
            scored_rows,
            table1_markdown,
            validation_curves,
            write_run_record,
        )
        from pipeline.training import read_run
        from rex.figures import plot_learning_curves

        args.annotators, swallowed = split_key_values(args.annotators)
        options = key_values(args.overrides + swallowed, ("baseline_limit", "limit", "tracking"))
        out = Path(args.out)
        first = first_sample(Path(args.data) / "test")
        problem, customers = sample_problem(first)
        reused = []
        if args.reuse_annotators:
            reused = [args.reuse_annotators]
            read_rows(args.reuse_annotators)  # fail now, not after the evaluation
        annotators = () if reused else tuple(args.annotators)
        kept = scored_rows(out / "evaluation", args.run) if args.reuse_classifiers else {}
        fresh = [d for d in args.run if d not in kept]
        if fresh or annotators or not kept:
            evaluate(
                args.data,
                fresh,
                out / "evaluation.new",
                annotators=annotators,
                limit=int(options["limit"]) if "limit" in options else None,
                baseline_limit=int(options.get("baseline_limit", 1000)),
                tracking=options.get("tracking"),
                progress=sys.stderr,
            )
        title = table_title(problem, customers)
        merge_evaluation(out / "evaluation", out / "evaluation.new", args.run, kept, title)
        table = table1_markdown(
            problem,
            customers,
            [out / "evaluation", *reused],
            args.run,
            cvrp_kept=first.cvrp_kept,
            pctsptw_compared=first.pctsptw_compared,
        )
        _atomic_write(out / "table1.md", kept_header(out / "table1.md") + table)
        runs = [read_run(d) for d in args.run]
        names = row_names(args.run)  # the table's: a repeated variant names its directory
        curves = validation_curves(runs, names)
        for run, name in zip(runs, names, strict=True):
            write_run_record(run, curves.get(name), out)
        missing = [name for name in names if name not in curves]
        if runs and len(missing) < len(runs):
            reference = {
                name: paper
                for r, name in zip(runs, names, strict=True)
                if (paper := paper_f1(problem, customers, r.name)) is not None
            }
            # a figure without some runs must not replace the one that had them
            figure = out / ("learning_curves_partial.png" if missing else "learning_curves.png")
            plot_learning_curves(
                curves,
                figure,
                reference=reference,
                title=f"{problem.upper()}-{customers}: validation macro-F1",
            )
        if missing:
            print(
                f"table1: no learning curve on record for {', '.join(missing)} (no curve.json in "
                "its run record, and its MLflow store does not hold it): "
                + (
                    "learning_curves.png is left as it was; learning_curves_partial.png has the "
                    "others"
                    if len(missing) < len(runs)
                    else "learning_curves.png is left as it was"
                ),
                file=sys.stderr,
            )
    except KeyboardInterrupt:  # the new rows go to evaluation.new first: the table is intact
        print(
            "table1: interrupted (Ctrl-C); the table is as it was, rerun the same command",
            file=sys.stderr,
        )
        return 130
    except (RexError, ValueError) as exc:
        print(f"table1: error: {exc}", file=sys.stderr)
        return 2
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
