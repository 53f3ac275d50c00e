"""Make the shards of a dataset: generate -> solve -> annotate (CF: question -> counterfactual -> annotate).

Every shard is a pure function of (config, split, shard index): its instance
seeds, its replacement seeds and its question draws come from deterministic
streams, so any worker can make any shard and the bytes are the same. An
instance the solver or annotator cannot handle is recorded with its reason
and replaced by the next seed of the shard's reserve stream.

This module runs shards on this machine, one after another; the Ray driver
(``pipeline/dataset/make.py``) hands the same ``make_shard`` calls to actors,
each holding one ``ShardTools`` across its shards.

Timings vary run to run, so they stay out of the shard bytes: each shard's
per-sample solve and annotate seconds go to a ``.timings.json`` sidecar.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.dataset.config import ACTUAL_SPLITS as SPLITS
from pipeline.dataset.config import SPLIT_NAMES, ConfigError, DataConfig
from pipeline.dataset.provenance import DATA_VERSION, code_commit
from pipeline.dataset.shards import Sample, ShardError, read_manifest, shard_name, write_shard
from rex.annotate import annotate, annotate_visited, make_annotator
from rex.counterfactual import counterfactual, sample_question
from rex.errors import RexError
from rex.problems import generate
from rex.problems.compared import CLASS_NAMES
from rex.solvers import make_solver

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
    """A made shard: its samples, the instances rejected on the way (seed, reason), timings.

    ``audit`` compares the labels of the shard's first routes with the audit
    annotator's (:func:`audit_counts`); None when nothing was audited.
    """

    split: str
    index: int
    samples: list[Sample]
    rejected: list[tuple[int, str]]
    timings: list[SampleTiming] = field(default_factory=list)
    audit: dict | None = None


@dataclass(frozen=True)
class ShardTools:
    """The solvers and annotators of one config, built once and reused across shards.

    ``cf_solver`` completes counterfactual routes; ``auditor`` re-labels the
    audit sample (None when the audit annotator is the dataset's own).
    """

    solver: object
    annotator: object
    cf_solver: object
    auditor: object | None

    @classmethod
    def for_config(cls, config: DataConfig) -> ShardTools:
        """Build the tools ``config`` names (a bad solver option raises ``UnsupportedError``)."""
        solver = make_solver(config.route_solver.name, **config.route_solver.options)
        cf = config.counterfactual.solver
        cf_solver = solver if cf is None else make_solver(cf.name, **cf.options)
        auditor, rules = None, label_rules(config)
        if config.audit.annotator != config.annotator and config.audit.fraction > 0:
            auditor = make_annotator(config.audit.annotator, **rules)
        annotator = make_annotator(config.annotator, **rules, **config.annotator_options)
        return cls(solver, annotator, cf_solver, auditor)


def split_sizes(config: DataConfig) -> dict[str, int]:
    """Instances per split (``cf`` last)."""
    return {name: getattr(config.splits, name) for name in SPLIT_NAMES}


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
    config: DataConfig,
    split: str,
    index: int,
    tools: ShardTools | None = None,
    on_sample=None,
) -> ShardResult:
    """Make shard ``index`` of ``split`` (pure: same inputs, same samples).

    ``tools`` are the solvers and annotators to reuse; built from ``config``
    when omitted. ``on_sample(done)`` is called after every finished sample
    (progress of a shard in flight).
    """
    tools = tools or ShardTools.for_config(config)
    if split == "cf":
        result = _make_cf_shard(config, index, tools, on_sample)
    else:
        samples, rejected, timings = _fill(
            instance_seeds(config, split, index),
            reserve_seeds(config, split, index),
            lambda seed: _actual_sample(config, seed, tools),
            on_sample,
        )
        result = ShardResult(split, index, samples, rejected, timings)
    return _with_audit(config, result, tools)


def _fill(seeds, reserve, make, on_sample):
    """``make(seed) -> (sample, timing)`` for every seed; a seed that fails (``RexError``) is
    recorded with its reason and replaced by the next seed of ``reserve``."""
    samples, rejected, timings = [], [], []
    for seed in seeds:
        while True:
            try:
                sample, timing = make(seed)
                samples.append(sample)
                timings.append(timing)
                break
            except RexError as exc:
                rejected.append((seed, str(exc)))
                seed = next(reserve, None)
                if seed is None:  # every replacement failed too: the config cannot be made
                    raise ShardError(
                        f"all {len(rejected)} seeds tried for this shard were rejected; the "
                        f"last reason: {exc}"
                    ) from None
        if on_sample is not None:
            on_sample(len(samples))
    return samples, rejected, timings


def audit_size(config: DataConfig, split: str, shard_samples: int, index: int = 0) -> int:
    """Routes of shard ``index`` the audit re-labels: none off the ``shard_stride``, else
    ``fraction`` of it, and enough for ``min_routes`` over the split's audited shards."""
    audit = config.audit
    if audit.fraction <= 0 or shard_samples == 0 or index % audit.shard_stride:
        return 0
    audited_shards = math.ceil(max(1, shard_count(config, split)) / audit.shard_stride)
    wanted = max(
        math.ceil(audit.fraction * shard_samples), math.ceil(audit.min_routes / audited_shards)
    )
    return min(shard_samples, wanted)


def audit_counts(names: tuple[str, ...], pairs) -> dict:
    """Confusion counts of (dataset label, audit label) edge pairs: ``confusion[dataset][audit]``."""
    confusion = np.zeros((len(names), len(names)), dtype=np.int64)
    for ours, theirs in pairs:
        confusion[ours, theirs] += 1
    return {"classes": list(names), "confusion": confusion.tolist()}


def _with_audit(config: DataConfig, result: ShardResult, tools: ShardTools) -> ShardResult:
    """Re-label the shard's first routes with the audit annotator and count agreement."""
    count = audit_size(config, result.split, len(result.samples), result.index)
    if count == 0 or tools.auditor is None:
        return result  # nothing asked, or the labels are the audit annotator's own
    auditor = tools.auditor
    names, pairs, routes, audited, failed = CLASS_NAMES[config.problem], [], 0, 0, []
    for sample in result.samples:
        if audited == count:
            break
        try:
            theirs = annotate_visited(
                sample.instance, sample.routes, auditor, instance_id=f"audit {sample.key}"
            ).labels
        except RexError as exc:
            # the audit checks the labels, it does not make them: a sample whose exact labels
            # cannot be proven (CP-SAT out of time) is recorded and the next one audited
            failed.append({"key": sample.key, "reason": str(exc)})
            continue
        audited += 1
        routes += len(sample.routes)
        for a, b in zip(sample.labels, theirs, strict=True):
            pairs.extend(zip(a, b, strict=True))
    audit = {"annotator": auditor.name, "samples": audited, "routes": routes}
    if failed:
        audit["failed"] = failed
    audit.update(audit_counts(names, pairs))
    return dataclasses.replace(result, audit=audit)


def label_rules(config: DataConfig) -> dict[str, str]:
    """The config's label rules as :func:`~rex.annotate.make_annotator` keywords."""
    return {"kept_rule": config.cvrp_kept, "pctsptw_compared": config.pctsptw_compared}


def _rules_meta(annotator) -> dict:
    """The non-default label rules of ``annotator`` (``cvrp_kept``, ``pctsptw_compared``) for a
    sample's record (evaluation labels baselines by them); nothing for the defaults, so records
    made before the rules existed stay byte-identical."""
    meta = {}
    if annotator.kept_rule != "unserved":
        meta["cvrp_kept"] = annotator.kept_rule
    if annotator.pctsptw_compared != "tsptw":
        meta["pctsptw_compared"] = annotator.pctsptw_compared
    return meta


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
        **_rules_meta(tools.annotator),
    }
    return Sample(f"seed-{seed:010d}", instance, solution.routes, labels.labels, meta), timing


def _make_cf_shard(config: DataConfig, index: int, tools: ShardTools, on_sample) -> ShardResult:
    """Counterfactual samples from the test split's instances (one question each).

    A best-effort counterfactual (it can no longer visit every customer) is
    kept and labelled on the customers it visits, its skipped customers in
    the record, unless ``counterfactual.skipping`` is ``reject``; one that
    cannot be built at all is rejected and replaced.
    """
    solver, annotator, cf_solver = tools.solver, tools.annotator, tools.cf_solver
    keep_skipping = config.counterfactual.skipping == "keep"
    test_seeds = [
        s for i in range(shard_count(config, "test")) for s in instance_seeds(config, "test", i)
    ]
    start = index * config.shard_size
    chosen = test_seeds[start : min(start + config.shard_size, config.splits.cf)]

    def make(seed: int):
        instance = generate(config.problem, config.customers, seed)
        started = time.perf_counter()
        actual = solver.solve(instance)
        question, cf, redraws = _counterfactual_of(
            config, seed, instance, actual, cf_solver, keep_skipping
        )
        solved = time.perf_counter()
        labels = annotate_visited(instance, cf.routes, annotator, instance_id=f"cf seed {seed}")
        timing = SampleTiming(f"seed-{seed:010d}", solved - started, time.perf_counter() - solved)
        meta = {
            "seed": seed,
            "solver": cf.solver,
            "annotator": labels.annotator,
            **_rules_meta(annotator),
            "objective": cf.evaluation.objective,
            "question": {
                "vehicle": question.vehicle,
                "step": question.step,
                "alternative": question.alternative,
            },
            "skipped": list(cf.skipped),
        }
        if redraws:  # recorded only when it happened: first-draw samples keep their bytes
            meta["redraws"] = redraws
        return Sample(f"seed-{seed:010d}", instance, cf.routes, labels.labels, meta), timing

    samples, rejected, timings = _fill(chosen, reserve_seeds(config, "cf", index), make, on_sample)
    return ShardResult("cf", index, samples, rejected, timings)


#: questions drawn on one test instance before it is replaced by the next reserve seed
MAX_QUESTION_DRAWS = 20


def _counterfactual_of(config, seed, instance, actual, cf_solver, keep_skipping):
    """``(question, counterfactual, redraws)`` for one test instance.

    A question whose counterfactual cannot be built (or skips customers where
    ``counterfactual.skipping`` is ``reject``) is followed by another question
    on the same instance, drawn from the same deterministic stream, so the CF
    split stays made of counterfactuals of test routes. Raises ``RexError``
    (the instance is then replaced) when the route has no question to ask or
    :data:`MAX_QUESTION_DRAWS` questions all fail.
    """
    rng = np.random.default_rng([config.seed, seed])
    reasons = []
    for draw in range(MAX_QUESTION_DRAWS):
        question = sample_question(rng, instance, actual)  # no alternative at all: replaced
        try:
            cf = counterfactual(instance, actual, question, cf_solver)
        except RexError as exc:
            reasons.append(str(exc))
            continue
        if cf.skipped and not keep_skipping:
            reasons.append(f"counterfactual skips customers {list(cf.skipped)}")
            continue
        return question, cf, draw
    raise RexError(
        f"no counterfactual could be built for {MAX_QUESTION_DRAWS} questions on this test "
        f"instance; the first: {reasons[0]}"
    )


def save_shard(config: DataConfig, result: ShardResult, seconds: float | None = None) -> None:
    """Write a made shard and its rejections into ``output/<split>/``; ``seconds``: the wall
    time it took to make, kept in its manifest entry."""
    directory = Path(config.output) / result.split
    rejected = directory / f"{shard_name(result.index)}.rejected.json"
    tmp = rejected.with_name(f".{rejected.name}.tmp")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps([{"seed": s, "reason": r} for s, r in result.rejected], indent=1))
        os.replace(tmp, rejected)
        _write_timings(directory / f"{shard_name(result.index)}.timings.json", result.timings)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise ShardError(f"cannot write into {directory}: {exc.strerror or exc}") from None
    write_shard(
        directory,
        result.index,
        result.samples,
        config.hash(),
        audit=result.audit,
        data_version=DATA_VERSION,
        commit=code_commit(),
        seconds=seconds,
    )


def _write_timings(path: Path, timings: list[SampleTiming]) -> None:
    rows = [
        {"key": t.key, "solve_seconds": t.solve_seconds, "annotate_seconds": t.annotate_seconds}
        for t in timings
    ]
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(rows, indent=1))
    os.replace(tmp, path)


def read_timings(directory: Path, shards=None) -> list[SampleTiming]:
    """Every per-sample timing recorded in a split directory (sidecars of its shards).

    ``shards``: only the sidecars of these shard names (a shard without one, made
    before sidecars existed, has none).
    """
    paths = sorted(Path(directory).glob("shard-*.tar.timings.json"))
    if shards is not None:
        wanted = {f"{name}.timings.json" for name in shards}
        paths = [path for path in paths if path.name in wanted]
    rows = []
    for path in paths:
        rows.extend(SampleTiming(**row) for row in json.loads(path.read_text()))
    return rows


def missing_shards(config: DataConfig) -> list[tuple[str, int]]:
    """(split, index) of every shard the manifests do not list yet (what a rerun makes).

    Raises
    ------
    ConfigError
        When the output already holds shards of another config: a dataset
        directory belongs to one config, and mixing two would lose both. Also
        when shards are missing and the ones there were made by another data
        version of the sample-making code (:mod:`pipeline.dataset.provenance`): a resume
        would mix two definitions of a sample.
    """
    todo, expected, versions = [], config.hash(), set()
    for split in (*SPLITS, "cf"):
        done = read_manifest(Path(config.output) / split)
        versions |= {e.version for e in done.values()}
        other = sorted({e.config_hash for e in done.values()} - {expected})
        if other:
            raise ConfigError(
                f"{config.output}/{split} holds shards of config hash {other[0]}, this config "
                f"is {expected}: choose another output (or remove that dataset)"
            )
        for index in range(shard_count(config, split)):
            if shard_name(index) not in done:
                todo.append((split, index))
    other = sorted(versions - {DATA_VERSION})
    if todo and other:
        raise ConfigError(
            f"{config.output} was made by data version {other[0]} of the sample-making code, "
            f"this code makes data version {DATA_VERSION}: a resume would mix the two; remake the "
            "dataset into another output (or run the code that made it)"
        )
    return todo
