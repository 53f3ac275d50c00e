"""Scheduled retraining: promote a better candidate to the registry alias ``champion``.

    python jobs/retrain.py --data /data/tsptw20 --model configs/model/ec_scbce.yaml \
        --name ec-tsptw20 [--margin 0.005] [--max-slowdown 1.5] output=/runs/retrain-tsptw20

With no new train shards it does nothing and says so (exit 0). Prints one
JSON line: the action (nothing-new / promoted / rejected), the reason and
the scores of candidate and champion on the same validation split.
"""

from __future__ import annotations

import argparse
import contextlib
import sys

from rex.stopping import run_job


def main(argv=None) -> int:
    """Run one retraining; exit 2 with one line on bad input, 3 when another run holds the lock."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory")
    parser.add_argument("--model", help="model config YAML")
    parser.add_argument("--name", required=True, help="registered model name, e.g. ec-tsptw20")
    parser.add_argument("--margin", type=float, default=0.005, help="macro-F1 gain needed")
    parser.add_argument("--max-slowdown", type=float, default=1.5, help="allowed time ratio")
    parser.add_argument(
        "--val-limit", type=int, default=2000, help="validation instances the two are scored on"
    )
    parser.add_argument("overrides", nargs="*", help="OmegaConf dot-list overrides")
    args = parser.parse_intermixed_args(argv)
    from pipeline.operations.retrain import RetrainBusy

    # the alias moves only after the candidate is scored: a stop promotes nothing
    return run_job(
        "retrain",
        lambda: _retrain(args),
        on_stop="promotion is its last step: rerun to retrain",
        exit_codes={RetrainBusy: 3},
    )


def _retrain(args) -> int:
    from pipeline.operations.retrain import result_json, retrain
    from pipeline.training.config import load_train_config

    config = load_train_config(args.model, args.overrides)
    with contextlib.redirect_stdout(sys.stderr):
        result = retrain(
            config,
            args.data,
            args.name,
            margin=args.margin,
            max_slowdown=args.max_slowdown,
            val_limit=args.val_limit,
        )
    print(f"retrain: {result.action}: {result.reason}", file=sys.stderr)
    print(result_json(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
