"""Reproduce the paper's Table 1 at a size this machine fits: five variants, annotator baselines.

Trains EC_ce, EC_cbce, EC_scbce, EC^-enc_scbce and EC^-dec_cbce on one dataset
(``jobs/train.py`` settings, ``--epochs`` each), evaluates them with the LKH,
exact and OR-Tools annotators on the test and CF splits (``jobs/evaluate.py``),
and prints the table next to the paper's macro-F1 for the same problem and N.

Usage: ``python bench/table1.py --data DIR --out DIR [--epochs 8] [--train 20000]
[--test 2000] [--baseline-routes 200] [--variants ec_ce ...] [overrides]``
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

from pipeline.table1.evaluation import evaluate
from pipeline.table1.paper import PAPER
from pipeline.training.config import load_train_config
from pipeline.training.data import dataset_problem
from pipeline.training.train import train

VARIANTS = ("ec_ce", "ec_cbce", "ec_scbce", "ec_minus_enc_scbce", "ec_minus_dec_cbce")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--epochs", type=int, default=8)
    parser.add_argument("--train", type=int, default=20_000)
    parser.add_argument("--test", type=int, default=2_000)
    parser.add_argument("--baseline-routes", type=int, default=200)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--tracking", help="MLflow tracking URI (default: local store)")
    parser.add_argument(
        "overrides", nargs="*", help="training dot-list overrides, e.g. optim.batch_size=64"
    )
    args = parser.parse_args()
    problem, customers = dataset_problem(args.data / "train")
    runs, timings = [], {}
    for variant in args.variants:
        overrides = [
            f"trainer.max_epochs={args.epochs}",
            f"data.train_limit={args.train}",
            f"output={args.out / variant}",
            *args.overrides,
        ]
        if args.tracking:
            overrides.append(f"tracking.uri={args.tracking}")
        started = time.perf_counter()
        with contextlib.redirect_stdout(sys.stderr):
            result = train(load_train_config(f"configs/model/{variant}.yaml", overrides), args.data)
        timings[variant] = time.perf_counter() - started
        runs.append(result.run_dir)
        print(
            f"{variant}: val macro-F1 {100 * result.val_macro_f1:.1f} %, "
            f"{result.train_routes_per_second:.0f} routes/s, peak RSS {result.peak_rss_mb:.0f} MB, "
            f"{timings[variant]:.0f} s",
            flush=True,
        )
    table = evaluate(
        args.data,
        runs,
        args.out / "table",
        annotators=("lkh", "exact", "ortools", "concorde"),
        limit=args.test,
        baseline_limit=args.baseline_routes,
        tracking=args.tracking,
        progress=sys.stderr,
    )
    print()
    print(table.table_markdown)
    paper = PAPER.get((problem, customers), {})
    print(f"| method | ours actual macro-F1 (%) | paper (%) {problem}-{customers} |")
    print("|---|---|---|")
    for row in table.rows:
        if row.split == "test":
            ours = "—" if row.macro_f1 != row.macro_f1 else f"{100 * row.macro_f1:.1f}"
            print(f"| {row.method} | {ours} | {paper.get(row.method, '—')} |")
    print(json.dumps({"train_seconds": timings, "epochs": args.epochs, "train": args.train}))


if __name__ == "__main__":
    main()
