"""Score trained classifiers and the annotator baselines on a dataset: the paper's Table 1.

    python jobs/evaluate.py --data data/tsptw20 --run runs/ec_scbce [--run ...] output=EVAL_DIR

Writes ``table.md``, ``table.csv`` and ``results.json`` into EVAL_DIR, logs them
to MLflow, and prints the markdown table.
"""

from __future__ import annotations

import argparse
import sys

from rex.errors import RexError
from rex.stopping import run_job


def main(argv=None) -> int:
    """Evaluate; exit 2 with one line on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory")
    parser.add_argument("--run", action="append", default=[], help="training run directory")
    parser.add_argument(
        "--annotators",
        nargs="*",
        default=["lkh", "exact", "ortools", "concorde"],
        help="annotator baselines (default: all; unavailable ones are listed as such)",
    )
    parser.add_argument("overrides", nargs="*", help="output=DIR limit=N baseline_limit=N ...")
    args = parser.parse_intermixed_args(argv)
    # its tables are written once, at the end: a stop leaves nothing half-written
    return run_job(
        "evaluate",
        lambda: _evaluate(args),
        on_stop="nothing written, rerun to evaluate",
        errors=(RexError, ValueError),
    )


def _evaluate(args) -> int:
    from pipeline.dataset.config import key_values, split_key_values
    from pipeline.table1.evaluation import evaluate

    args.annotators, swallowed = split_key_values(args.annotators)
    options = key_values(
        args.overrides + swallowed,
        ("output", "limit", "baseline_limit", "tracking", "experiment"),
    )
    result = evaluate(
        args.data,
        args.run,
        options.get("output", "eval"),
        annotators=tuple(args.annotators),
        limit=int(options["limit"]) if "limit" in options else None,
        baseline_limit=int(options.get("baseline_limit", 200)),
        tracking=options.get("tracking"),
        experiment=options.get("experiment", "rex"),
        progress=sys.stderr,
    )
    print(result.table_markdown)
    print(f"written to {result.output}/table.md and table.csv", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
