"""The main job: build an annotated route dataset as verified WebDataset shards.

``python jobs/make_dataset.py [--config configs/data/tsptw20.yaml] [key=value ...]``
runs on an embedded local Ray with small embedded defaults; under ``ray job
submit -- python jobs/make_dataset.py ...`` it joins the cluster (``RAY_ADDRESS``).
Overrides use OmegaConf's dot-list form (``splits.train=2000
output=/data/tsptw20``). A rerun makes only the shards the manifests do not
list yet. ``--no-ray`` makes the shards one after another in this process.
Ctrl-C or SIGTERM stops it between writes (exit 130 / 143), saying how many
shards it made; the same command resumes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from types import SimpleNamespace

from pipeline.dataset.audit_gate import AuditHopeless
from pipeline.dataset.card import audit_failure, audit_summary, goal_shortfall, write_card
from pipeline.dataset.config import SPLIT_NAMES as SPLITS
from pipeline.dataset.config import ConfigError, load_config
from pipeline.dataset.make import ShardFailed, make_dataset
from pipeline.dataset.progress import dataset_progress
from pipeline.dataset.progress_line import ProgressLine
from pipeline.dataset.samples import missing_shards, shard_count
from pipeline.dataset.shards import verify
from pipeline.ray_workdir import ray_working_copy
from rex.errors import RexError
from rex.stopping import run_job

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
]


def main(argv=None) -> int:
    """Make every missing shard of the configured dataset, with progress and a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", help="dataset config YAML (default: embedded small config)")
    parser.add_argument("overrides", nargs="*", help="OmegaConf dot-list overrides")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="Ray actors making shards, 1 CPU each (default: one per CPU of the cluster)",
    )
    parser.add_argument("--no-ray", action="store_true", help="make the shards in this process")
    args = parser.parse_intermixed_args(argv)
    known = SimpleNamespace(config=None, todo=[])
    return run_job(
        "make_dataset",
        lambda: _run(args, known),
        on_stop=lambda: _kept_and_left(known.config, known.todo),
        errors=(RexError, ShardFailed),
    )


def _run(args, known: SimpleNamespace) -> int:
    """Make the dataset; its exit status. ``known`` gets the config and the shards left as
    soon as they are known, for the line a stop prints."""
    defaults = [] if args.config else EMBEDDED_DEFAULTS
    config = known.config = load_config(args.config, defaults + args.overrides)
    copy = ray_working_copy()
    if copy is not None and not Path(config.output).is_absolute():
        raise ConfigError(
            f"output={config.output} would be written into Ray's temporary copy of the job's "
            f"working directory ({copy}), lost with the cluster's session: give an absolute "
            f"output (e.g. output=$PWD/{config.output})"
        )
    todo = known.todo = missing_shards(config)
    total = sum(shard_count(config, s) for s in SPLITS)
    print(
        f"{config.problem}-{config.customers} -> {config.output}: "
        f"{len(todo)} of {total} shards to make",
        file=sys.stderr,
        flush=True,
    )
    if todo and len(todo) < total:  # a resumed run: what the earlier runs made and cost
        print(f"  so far: {dataset_progress(config).line()}", file=sys.stderr, flush=True)
    started = time.perf_counter()
    try:
        run = make_dataset(config, workers=args.workers, use_ray=not args.no_ray)
    except AuditHopeless as exc:  # the card shows the failing audit of what was made
        write_card(config)
        print(f"make_dataset: error: {exc}", file=sys.stderr)
        return 1
    reports = {
        s: verify(
            f"{config.output}/{s}", on_shard=ProgressLine(f"make_dataset: verify {s}", "shards")
        )
        for s in SPLITS
        if shard_count(config, s)
    }
    card = write_card(config)
    audit = audit_summary(config)
    summary = {
        "output": config.output,
        "card": str(card),
        "config_hash": config.hash(),
        "shards_made": run.shards,
        "instances_made": run.instances,
        "rejected": run.rejected,
        "seconds": round(time.perf_counter() - started, 2),
        "verified": {s: r.ok for s, r in reports.items()},
        "label_agreement": audit.agreement if audit else None,
    }
    print(json.dumps(summary))
    for split, report in reports.items():
        for problem in report.problems:
            print(f"make_dataset: {split}: {problem}", file=sys.stderr)
    shortfall = goal_shortfall(config, audit)
    if shortfall:
        print(f"make_dataset: note: {shortfall}", file=sys.stderr)
    failure = audit_failure(config, audit)
    if failure:
        print(f"make_dataset: error: {failure}", file=sys.stderr)
        return 1
    return 0 if all(r.ok for r in reports.values()) else 1


def _kept_and_left(config, todo) -> str:
    """What an interrupted run made and kept, and how to go on."""
    if config is None or not todo:
        return "rerun the same command to resume"
    made = len(todo) - len(missing_shards(config))
    return (
        f"{made} of the {len(todo)} missing shards made and kept, {len(todo) - made} left "
        "(shards in progress were discarded); rerun the same command to resume"
    )


if __name__ == "__main__":
    sys.exit(main())
