"""Make the shards of a dataset: generate -> solve -> annotate (CF: question -> counterfactual -> annotate).

Every shard is a pure function of (config, split, shard index): its instance
seeds, its replacement seeds and its question draws come from deterministic
streams, so any worker can make any shard and the bytes are the same. An
instance the solver or annotator cannot handle is recorded with its reason
and replaced by the next seed of the shard's reserve stream.

This module runs shards on this machine, one after another; the Ray driver
(``pipeline/ray_driver.py``) hands the same ``make_shard`` calls to actors,
each holding one ``ShardTools`` across its shards.

Timings vary run to run, so they stay out of the shard bytes: each shard's
per-sample solve and annotate seconds go to a ``.timings.json`` sidecar.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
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
class SampleTiming:
    """Seconds one sample took: solving its route(s) and annotating them."""

    key: str
    solve_seconds: float
    annotate_seconds: float


@dataclass(frozen=True)
class ShardResult:
    """A made shard: its samples, the instances rejected on the way (seed, reason), timings."""

    split: str
    index: int
    samples: list[Sample]
    rejected: list[tuple[int, str]]
    timings: list[SampleTiming] = field(default_factory=list)


@dataclass(frozen=True)
class ShardTools:
    """The route solver and annotator of one config, built once and reused across shards."""

    solver: object
    annotator: object

    @classmethod
    def for_config(cls, config: DataConfig) -> ShardTools:
        """Build the tools ``config`` names."""
        return cls(
            make_solver(config.route_solver.name, **config.route_solver.options),
            make_annotator(config.annotator),
        )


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


def make_shard(
    config: DataConfig, split: str, index: int, tools: ShardTools | None = None
) -> ShardResult:
    """Make shard ``index`` of ``split`` (pure: same inputs, same samples).

    ``tools`` are the solver and annotator to reuse; built from ``config`` when omitted.
    """
    tools = tools or ShardTools.for_config(config)
    if split == "cf":
        return _make_cf_shard(config, index, tools)
    samples, rejected, timings = [], [], []
    reserve = reserve_seeds(config, split, index)
    for seed in instance_seeds(config, split, index):
        while True:
            try:
                sample, timing = _actual_sample(config, seed, tools)
                samples.append(sample)
                timings.append(timing)
                break
            except RexError as exc:
                rejected.append((seed, str(exc)))
                seed = next(reserve)
    return ShardResult(split, index, samples, rejected, timings)


def _actual_sample(config: DataConfig, seed: int, tools: ShardTools):
    instance = generate(config.problem, config.customers, seed)
    started = time.perf_counter()
    solution = tools.solver.solve(instance)
    solved = time.perf_counter()
    labels = annotate(instance, solution, tools.annotator, instance_id=f"seed {seed}")
    timing = SampleTiming(f"seed-{seed:010d}", solved - started, time.perf_counter() - solved)
    # no timings in the record: they vary run to run, and shards must be byte-identical
    meta = {
        "seed": seed,
        "solver": solution.solver,
        "annotator": labels.annotator,
        "objective": instance.evaluate(solution.routes).objective,
    }
    return Sample(f"seed-{seed:010d}", instance, solution.routes, labels.labels, meta), timing


def _make_cf_shard(config: DataConfig, index: int, tools: ShardTools) -> ShardResult:
    """Counterfactual samples from the test split's instances (one question each)."""
    solver, annotator = tools.solver, tools.annotator
    test_seeds = [
        s for i in range(shard_count(config, "test")) for s in instance_seeds(config, "test", i)
    ]
    start = index * config.shard_size
    chosen = test_seeds[start : min(start + config.shard_size, config.splits.cf)]
    samples, rejected, timings = [], [], []
    reserve = reserve_seeds(config, "cf", index)
    for seed in chosen:
        while True:
            try:
                instance = generate(config.problem, config.customers, seed)
                started = time.perf_counter()
                actual = solver.solve(instance)
                rng = np.random.default_rng([config.seed, seed])
                question = sample_question(rng, instance, actual)
                cf = counterfactual(instance, actual, question, solver)
                if cf.skipped:
                    raise RexError(f"counterfactual skips customers {list(cf.skipped)}")
                solved = time.perf_counter()
                labels = annotate(instance, cf.routes, annotator, instance_id=f"cf seed {seed}")
                timings.append(
                    SampleTiming(
                        f"seed-{seed:010d}", solved - started, time.perf_counter() - solved
                    )
                )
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
    return ShardResult("cf", index, samples, rejected, timings)


def save_shard(config: DataConfig, result: ShardResult) -> None:
    """Write a made shard and its rejections into ``output/<split>/``."""
    directory = Path(config.output) / result.split
    directory.mkdir(parents=True, exist_ok=True)
    rejected = directory / f"{shard_name(result.index)}.rejected.json"
    tmp = rejected.with_name(f".{rejected.name}.tmp")
    tmp.write_text(json.dumps([{"seed": s, "reason": r} for s, r in result.rejected], indent=1))
    os.replace(tmp, rejected)
    _write_timings(directory / f"{shard_name(result.index)}.timings.json", result.timings)
    write_shard(directory, result.index, result.samples, config.hash())


def _write_timings(path: Path, timings: list[SampleTiming]) -> None:
    rows = [
        {"key": t.key, "solve_seconds": t.solve_seconds, "annotate_seconds": t.annotate_seconds}
        for t in timings
    ]
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(rows, indent=1))
    os.replace(tmp, path)


def read_timings(directory: Path) -> list[SampleTiming]:
    """Every per-sample timing recorded in a split directory (sidecars of its shards)."""
    rows = []
    for path in sorted(Path(directory).glob("shard-*.tar.timings.json")):
        rows.extend(SampleTiming(**row) for row in json.loads(path.read_text()))
    return rows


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
