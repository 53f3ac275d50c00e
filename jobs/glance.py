"""Rewrite the README's generated blocks: Table 1 at a glance and the N = 50 datasets.

    python jobs/glance.py            # rewrite README.md's blocks between their markers
    python jobs/glance.py --check    # exit 1 when the README differs from the records

The glance block's cells are the actual-route macro-F1 of the rows of
``results/table1/<problem><N>/table1.md`` with the paper's figure beside them (a size
appears once one of its tables exists); the datasets block has a row per dataset of the
experiment (``--experiment``), its figures from its committed card.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rex.errors import RexError
from rex.stopping import run_job


def main(argv=None) -> int:
    """Rewrite (or check) the README's blocks; 2 with one line when it lacks a marker."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--readme", default="README.md", help="the README to rewrite")
    parser.add_argument("--results", default="results/table1", help="the Table-1 tables' folder")
    parser.add_argument(
        "--experiment",
        default="configs/experiments/table1-n50.yaml",
        help="the experiment whose datasets the datasets block lists, from its cards folder",
    )
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 when the README is stale"
    )
    args = parser.parse_args(argv)
    # a README that is not there (or not readable) is the user's to fix: one line, exit 2
    return run_job("glance", lambda: _run(args), errors=(RexError, OSError))


def readme_blocks(text: str, args) -> str:
    """``text`` with both generated blocks rewritten."""
    from pipeline.dataset.cards_glance import datasets_readme
    from pipeline.experiment.spec import load_experiment
    from pipeline.table1.glance import glance_readme

    plan = load_experiment(args.experiment)
    datasets = [(step.name, step.config) for step in plan.datasets]
    text = glance_readme(text, args.results, args.readme)
    return datasets_readme(text, datasets, plan.config.cards or "results/datasets", args.readme)


def _run(args) -> int:
    """Rewrite the blocks, or compare them; the exit status."""
    from rex.atomic import write_atomic

    text = Path(args.readme).read_text()
    new = readme_blocks(text, args)
    if args.check:
        if new != text:
            print(f"{args.readme}: stale; run python jobs/glance.py", file=sys.stderr)
            return 1
        return 0
    if new != text:
        write_atomic(args.readme, new)
    print(f"{args.readme}: {'rewritten' if new != text else 'already current'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
