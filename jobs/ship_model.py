"""Ship a finished training run's classifier into the repository's models folder.

    python jobs/ship_model.py --run runs/experiments/table1-n50/tsptw50/ec_ce \
        --data-config configs/data/tsptw50.yaml --out models/tsptw50/ec_ce

Writes ``classifier.pt`` (float16 when that keeps the test macro-F1 within 0.05 pp),
``model.json`` (dataset config, data version, recipe, its figures on the whole test
split and on its first shards) and ``README.md`` (the model card). The dataset's test
split must be on disk. Exit 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys

from rex.stopping import run_job


def main(argv=None) -> int:
    """Ship the run; print what model.json says of it."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="finished training run directory")
    parser.add_argument("--data-config", required=True, help="the dataset config it trained on")
    parser.add_argument("--out", required=True, help="models/<table>/<variant>")
    parser.add_argument("--shards", type=int, default=2, help="first test shards to record")
    parser.add_argument("overrides", nargs="*", help="the dataset config's dot-list overrides")
    args = parser.parse_intermixed_args(argv)
    return run_job("ship_model", lambda: _ship(args), on_stop="rerun the same command")


def _ship(args) -> int:
    from dataclasses import asdict

    from pipeline.dataset.config import load_config
    from pipeline.operations.shipping import ship

    record = ship(args.run, load_config(args.data_config, args.overrides), args.out,
                  shards=args.shards)  # fmt: skip
    print(json.dumps({k: v for k, v in asdict(record).items() if k not in ("recipe", "dataset")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
