"""The whole chain on embedded defaults: dataset -> EC_scbce training -> Table-1 evaluation.

    python jobs/run_all.py [--no-ray] [--epochs 15] [--train 200] [--out runs/quickstart]

Makes a small TSPTW-20 dataset on Ray (local unless ``RAY_ADDRESS`` names a
cluster), trains EC with the step-wise class-balanced loss for a few epochs,
scores it and the LKH, exact and OR-Tools annotators on the test and CF
splits, then prints the table, where the MLflow run is and how to open the
MLflow UI on it. Every step resumes: the dataset makes only missing shards.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path = [p for p in sys.path if Path(p).resolve() != Path(__file__).resolve().parent]

from rex.stopping import run_job  # noqa: E402


def main(argv=None) -> int:
    """Run the chain; exit 2 with one line on bad input, 1 when the dataset fails to verify.

    A stop by Ctrl-C or SIGTERM exits 130 or 143, as the dataset and training jobs do:
    rerunning the same command resumes the dataset and the training run.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/quickstart", help="where data, run and table go")
    parser.add_argument("--train", type=int, default=200, help="training instances")
    parser.add_argument("--epochs", type=int, default=15)
    parser.add_argument("--no-ray", action="store_true", help="make the dataset in-process")
    parser.add_argument("--tracking", help="MLflow tracking URI (default: local SQLite store)")
    args = parser.parse_intermixed_args(argv)
    out = Path(args.out)
    data = out / "data" / "tsptw20"
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import make_dataset as dataset_job

    dataset = [
        "problem=tsptw",
        "customers=20",
        f"splits.train={args.train}",
        f"splits.val={max(20, args.train // 10)}",
        f"splits.test={max(20, args.train // 10)}",
        f"splits.cf={max(10, args.train // 20)}",
        "shard_size=50",
        "annotator=exact",  # a small demo set: exact labels cost little, and need no audit
        f"output={data}",
    ]
    code = dataset_job.main(
        ["--config", "configs/data/tsptw20.yaml", *dataset] + (["--no-ray"] if args.no_ray else [])
    )
    if code:
        return code
    return run_job("run_all", lambda: _train_and_evaluate(args, out, data))


def _train_and_evaluate(args, out: Path, data: Path) -> int:
    """Train the EC on the dataset and write its table; the exit status."""
    from pipeline.operations.tracking import ui_hint
    from pipeline.table1.evaluation import evaluate
    from pipeline.training.config import load_train_config
    from pipeline.training.train import train

    # small batches: a 200-route dataset gives a few optimiser steps per epoch
    overrides = [
        f"trainer.max_epochs={args.epochs}",
        "optim.batch_size=32",
        "trainer.log_every_n_steps=1",  # 7 steps an epoch: step losses logged at all
        f"output={out / 'ec_scbce'}",
    ]
    if args.tracking:
        overrides.append(f"tracking.uri={args.tracking}")
    run = train(load_train_config("configs/model/ec_scbce.yaml", overrides), data)
    result = evaluate(
        data,
        [run.run_dir],
        out / "table",
        annotators=("lkh", "exact", "ortools"),
        baseline_limit=20,
        tracking=args.tracking,
        progress=sys.stderr,
    )
    print()
    print(result.table_markdown)
    print(f"dataset: {data} (card: {data / 'README.md'})")
    print(f"training run: {run.run_dir}; MLflow run {run.run_id} in experiment {run.experiment!r}")
    print(f"registered model: {run.registered_model} version {run.model_version}")
    print(f"MLflow store: {run.tracking_uri}")
    print(f"open the UI: {ui_hint(run.tracking_uri)}")
    print(json.dumps({"run_id": run.run_id, "table": f"{result.output}/table.md"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
