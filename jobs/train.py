"""Train one edge-classifier variant on a dataset and track it in MLflow.

    python jobs/train.py --data data/tsptw20 --model configs/model/ec_scbce.yaml \
        trainer.max_epochs=2 output=runs/ec_scbce

Rerunning the same command continues an interrupted run (SIGTERM, SIGKILL, a
crash) from its last epoch in the same MLflow run; SIGTERM exits with 143, Ctrl-C with 130.
Overrides are OmegaConf dot-lists over the model config (``optim.lr=1e-4``,
``data.train_limit=20000``, ``tracking.uri=http://127.0.0.1:5000``). Prints a
JSON summary (run directory, MLflow run, scores, throughput) on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from dataclasses import asdict

from rex.stopping import run_job


def main(argv=None) -> int:
    """Train the configured variant; exit 2 with one line on a bad config or dataset."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory (train/val/test splits)")
    parser.add_argument("--model", help="model config YAML (default: EC with step-wise CBCE)")
    parser.add_argument("overrides", nargs="*", help="OmegaConf dot-list overrides")
    args = parser.parse_intermixed_args(argv)

    def work() -> int:
        from pipeline.dataset.shards import require_splits
        from pipeline.training.config import load_train_config

        config = load_train_config(args.model, args.overrides)
        require_splits(args.data, ("train", "val", "test"))  # before torch's import (seconds)
        from pipeline.training.train import train

        # Lightning's progress bar writes to stdout; keep stdout for the JSON summary
        with contextlib.redirect_stdout(sys.stderr):
            result = train(config, args.data)
        print(json.dumps(asdict(result)))
        return 0

    # a stop inside the epochs is the training's own line (TrainingInterrupted); outside
    # them (reading data, the final test) the wrapper's
    return run_job(
        "train", work, on_stop="rerun the same command to resume from the last checkpoint"
    )


if __name__ == "__main__":
    sys.exit(main())
