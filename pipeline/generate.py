"""Make the shards of a dataset: generate -> solve -> annotate (CF: question -> counterfactual -> annotate).

Every shard is a pure function of (config, split, shard index): its instance
seeds, its replacement seeds and its question draws come from deterministic
streams, so any worker can make any shard and the bytes are the same. An
instance the solver or annotator cannot handle is recorded with its reason
and replaced by the next seed of the shard's reserve stream.

This module runs shards on this machine, one after another; the Ray driver
(issue 4, not built yet) will hand the same ``make_shard`` calls to actors.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.config import DataConfig
from pipeline.shards import Sample, read_manifest, shard_name, write_shard
from rex.annotate import annotate, make_annotator
from rex.counterfactual import counterfactual, sample_question
from rex.errors import RexError
from rex.problems import generate
from rex.solvers import make_solver

SPLITS = ("train", "val", "test")
# replacement seeds live far above the instance seeds, one block per split and shard
_RESERVE = 1_000_000_000
_RESERVE_BLOCK = 1_000


@dataclass(frozen=True)
class ShardResult:
    """A made shard: its samples and the instances rejected on the way (seed, reason)."""

    split: str
    index: int
    samples: list[Sample]
    rejected: list[tuple[int, str]]


def split_sizes(config: DataConfig) -> dict[str, int]:
    """Instances per split (``cf`` last)."""
    s = config.splits
    return {"train": s.train, "val": s.val, "test": s.test, "cf": s.cf}


def shard_count(config: DataConfig, split: str) -> int:
    """Number of shards of ``split``."""
    return -(-split_sizes(config)[split] // config.shard_size)


def instance_seeds(config: DataConfig, split: str, index: int) -> list[int]:
    """First-choice seeds of shard ``index``: contiguous over train, val, test (as the reference)."""
    sizes = split_sizes(config)
    offset = sum(sizes[s] for s in SPLITS[: SPLITS.index(split)]) if split in SPLITS else 0
    start = index * config.shard_size
    stop = min(start + config.shard_size, sizes[split])
    return [config.seed + offset + i for i in range(start, stop)]


def reserve_seeds(config: DataConfig, split: str, index: int):
    """The shard's replacement seeds, in order."""
    block = (*SPLITS, "cf").index(split) * 100_000 + index
    base = config.seed + _RESERVE + block * _RESERVE_BLOCK
    return iter(range(base, base + _RESERVE_BLOCK))


def make_shard(config: DataConfig, split: str, index: int) -> ShardResult:
    """Make shard ``index`` of ``split`` (pure: same inputs, same samples)."""
    if split == "cf":
        return _make_cf_shard(config, index)
    solver = make_solver(config.route_solver.name, **config.route_solver.options)
    annotator = make_annotator(config.annotator)
    samples, rejected, reserve = [], [], reserve_seeds(config, split, index)
    for seed in instance_seeds(config, split, index):
        while True:
            try:
                samples.append(_actual_sample(config, seed, solver, annotator))
                break
            except RexError as exc:
                rejected.append((seed, str(exc)))
                seed = next(reserve)
    return ShardResult(split, index, samples, rejected)


def _actual_sample(config: DataConfig, seed: int, solver, annotator) -> Sample:
    instance = generate(config.problem, config.customers, seed)
    solution = solver.solve(instance)
    labels = annotate(instance, solution, annotator, instance_id=f"seed {seed}")
    # no timings in the record: they vary run to run, and shards must be byte-identical
    meta = {
        "seed": seed,
        "solver": solution.solver,
        "annotator": labels.annotator,
        "objective": instance.evaluate(solution.routes).objective,
    }
    return Sample(f"seed-{seed:010d}", instance, solution.routes, labels.labels, meta)


def _make_cf_shard(config: DataConfig, index: int) -> ShardResult:
    """Counterfactual samples from the test split's instances (one question each)."""
    solver = make_solver(config.route_solver.name, **config.route_solver.options)
    annotator = make_annotator(config.annotator)
    test_seeds = [
        s for i in range(shard_count(config, "test")) for s in instance_seeds(config, "test", i)
    ]
    start = index * config.shard_size
    chosen = test_seeds[start : min(start + config.shard_size, config.splits.cf)]
    samples, rejected, reserve = [], [], reserve_seeds(config, "cf", index)
    for seed in chosen:
        while True:
            try:
                instance = generate(config.problem, config.customers, seed)
                actual = solver.solve(instance)
                rng = np.random.default_rng([config.seed, seed])
                question = sample_question(rng, instance, actual)
                cf = counterfactual(instance, actual, question, solver)
                if cf.skipped:
                    raise RexError(f"counterfactual skips customers {list(cf.skipped)}")
                labels = annotate(instance, cf.routes, annotator, instance_id=f"cf seed {seed}")
                meta = {
                    "seed": seed,
                    "solver": cf.solver,
                    "annotator": labels.annotator,
                    "objective": cf.evaluation.objective,
                    "question": {
                        "vehicle": question.vehicle,
                        "step": question.step,
                        "alternative": question.alternative,
                    },
                }
                samples.append(
                    Sample(f"seed-{seed:010d}", instance, cf.routes, labels.labels, meta)
                )
                break
            except RexError as exc:
                rejected.append((seed, str(exc)))
                seed = next(reserve)
    return ShardResult("cf", index, samples, rejected)


def save_shard(config: DataConfig, result: ShardResult) -> None:
    """Write a made shard and its rejections into ``output/<split>/``."""
    directory = Path(config.output) / result.split
    directory.mkdir(parents=True, exist_ok=True)
    rejected = directory / f"{shard_name(result.index)}.rejected.json"
    tmp = rejected.with_name(f".{rejected.name}.tmp")
    tmp.write_text(json.dumps([{"seed": s, "reason": r} for s, r in result.rejected], indent=1))
    os.replace(tmp, rejected)
    write_shard(directory, result.index, result.samples, config.hash())


def progress_line(
    done: int, total: int, result: ShardResult, instances: int, elapsed: float
) -> str:
    """One progress line: shards done, this shard's counts, rate and ETA."""
    eta = elapsed / done * (total - done)
    return (
        f"[{done}/{total}] {result.split} shard {result.index}: {len(result.samples)} samples, "
        f"{len(result.rejected)} rejected | {instances / elapsed:.1f} inst/s, ETA {eta:.0f} s"
    )


def missing_shards(config: DataConfig) -> list[tuple[str, int]]:
    """(split, index) of every shard the manifests do not list yet (what a rerun makes)."""
    todo = []
    for split in (*SPLITS, "cf"):
        done = read_manifest(Path(config.output) / split)
        for index in range(shard_count(config, split)):
            entry = done.get(shard_name(index))
            if entry is None or entry.config_hash != config.hash():
                todo.append((split, index))
    return todo
