"""The main job: build an annotated route dataset as verified WebDataset shards.

``python jobs/annotate.py [--config configs/data/tsptw20.yaml] [key=value ...]``
runs on an embedded local Ray with small embedded defaults; under ``ray job
submit -- python jobs/annotate.py ...`` it joins the cluster (``RAY_ADDRESS``).
Overrides use OmegaConf's dot-list form (``splits.train=2000
output=/data/tsptw20``). A rerun makes only the shards the manifests do not
list yet. ``--no-ray`` makes the shards one after another in this process.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from pipeline.card import write_card
from pipeline.config import load_config
from pipeline.generate import (
    ShardTools,
    make_shard,
    missing_shards,
    progress_line,
    save_shard,
    shard_count,
)
from pipeline.shards import verify
from rex.errors import RexError

# small enough to finish in seconds on a laptop
EMBEDDED_DEFAULTS = [
    "problem=tsptw",
    "customers=20",
    "splits.train=8",
    "splits.val=2",
    "splits.test=2",
    "splits.cf=2",
    "shard_size=4",
    "output=data/tsptw20",
    "route_solver.options.solution_limit=100",
]
SPLITS = ("train", "val", "test", "cf")


def _run_here(config, todo) -> tuple[int, int]:
    """Make the shards one after another in this process."""
    started, instances, rejected = time.perf_counter(), 0, 0
    tools = ShardTools.for_config(config)
    for done, (split, index) in enumerate(todo, start=1):
        result = make_shard(config, split, index, tools)
        save_shard(config, result)
        instances += len(result.samples)
        rejected += len(result.rejected)
        elapsed = time.perf_counter() - started
        print(
            progress_line(done, len(todo), result, instances, elapsed), file=sys.stderr, flush=True
        )
    return instances, rejected


def main(argv=None) -> int:
    """Make every missing shard of the configured dataset, with progress and a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="dataset config YAML (default: embedded small config)")
    parser.add_argument("overrides", nargs="*", help="OmegaConf dot-list overrides")
    parser.add_argument("--workers", type=int, default=2, help="Ray actors making shards")
    parser.add_argument("--no-ray", action="store_true", help="make the shards in this process")
    args = parser.parse_args(argv)
    try:
        defaults = [] if args.config else EMBEDDED_DEFAULTS
        config = load_config(args.config, defaults + args.overrides)
        todo = missing_shards(config)
        total = sum(shard_count(config, s) for s in SPLITS)
        print(
            f"{config.problem}-{config.customers} -> {config.output}: "
            f"{len(todo)} of {total} shards to make",
            file=sys.stderr,
        )
        started = time.perf_counter()
        if args.no_ray:
            instances, rejected = _run_here(config, todo)
        else:
            from pipeline.ray_driver import run_on_ray, start_ray

            start_ray()
            run = run_on_ray(config, workers=args.workers)
            instances, rejected = run.instances, run.rejected
        reports = {s: verify(f"{config.output}/{s}") for s in SPLITS if shard_count(config, s)}
        card = write_card(config)
        summary = {
            "output": config.output,
            "card": str(card),
            "config_hash": config.hash(),
            "shards_made": len(todo),
            "instances_made": instances,
            "rejected": rejected,
            "seconds": round(time.perf_counter() - started, 2),
            "verified": {s: r.ok for s, r in reports.items()},
        }
        print(json.dumps(summary))
        return 0 if all(r.ok for r in reports.values()) else 1
    except RexError as exc:
        print(f"annotate: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
