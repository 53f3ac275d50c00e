"""``rex data verify|stats|progress DIR`` (or ``progress --config C``), in the ``rex`` command.

The library never imports the pipeline (docs/architecture.md); the ``rex`` command finds
this module through the ``rex.commands`` entry point instead.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from pipeline.dataset.config import SPLIT_NAMES as SPLITS
from pipeline.dataset.progress_line import ProgressLine
from pipeline.dataset.shards import (
    check_dataset,
    iter_dataset,
    read_manifest,
    split_dirs,
    verify,
)
from rex.errors import RexError


def register(subparsers) -> None:
    """Add the ``data`` command group to the ``rex`` parser."""
    data = subparsers.add_parser("data", help="verify or summarise a dataset directory")
    commands = data.add_subparsers(dest="data_command", required=True, parser_class=type(data))
    check = commands.add_parser("verify", help="recompute hashes and counts against the manifest")
    check.add_argument("directory", help="a dataset root (every split) or one split directory")
    check.add_argument(
        "--quick",
        action="store_true",
        help="sizes and sha256 only, without decoding every sample (seconds instead of "
        "minutes for a paper-size N = 50 dataset)",
    )
    check.add_argument(
        "--against",
        metavar="PUBLISHED",
        help="also compare with a published dataset: its SHA256SUMS (every shard's sha256) "
        "or, for a card without one, its manifest_summary.json (each split's bytes, seeds "
        "and audit); results/datasets/<name>/. Is this remade copy the same data? Shards "
        "and splits not made yet are counted, not failed",
    )
    check.set_defaults(handler=_verify)
    stats = commands.add_parser("stats", help="counts and class ratios of a dataset")
    stats.add_argument("directory", help="a dataset root (every split) or one split directory")
    stats.set_defaults(handler=_stats)
    progress = commands.add_parser(
        "progress",
        help="shards made so far, the worker-hours left, the pace of the last half hour's "
        "shards and the wall time left at it, and the pid of the job making it now "
        "(being_made_by, null when none is), of a dataset directory or config",
    )
    progress.add_argument(
        "--config",
        help="dataset config YAML (as given to jobs/make_dataset.py); without it, the one "
        "argument is the dataset directory, whose job recorded its config there",
    )
    progress.add_argument(
        "overrides",
        nargs="*",
        metavar="DIR | OVERRIDE",
        help="the dataset directory, or with --config the same overrides",
    )
    progress.add_argument(
        "--line",
        action="store_true",
        help="one line of text (made, left, ETA, the job) instead of the JSON summary",
    )
    progress.set_defaults(handler=_progress)


def split_directories(directory: str) -> list[Path]:
    """A split directory itself, or every split of a dataset root (what ``--data`` takes)."""
    root = Path(directory)
    check_dataset(root)  # one root (or split), one config and data version, for every command
    splits = split_dirs(root)
    if not splits:
        raise RexError(
            f"{directory} has no manifest.json and no split directories with one "
            f"({', '.join(SPLITS)}): not a dataset"
        )
    return splits


def _verify(args: argparse.Namespace) -> dict:
    checked, versions = {}, set()
    decode = not getattr(args, "quick", False)
    for split in split_directories(args.directory):
        report = verify(
            split, decode=decode, on_shard=ProgressLine(f"rex data verify: {split.name}", "shards")
        )
        if not report.ok:
            raise RexError(f"{split} fails verification: " + "; ".join(report.problems))
        checked[split.name] = len(report.good)
        versions |= set(report.data_versions)
    if len(versions) > 1:
        raise RexError(
            f"{args.directory} mixes data versions {sorted(versions)} across its splits "
            "(made by different sample-making code)"
        )
    result = {
        "directory": args.directory,
        "ok": True,
        "shards": checked,
        "data_version": next(iter(versions), None),
        "checked": "sizes, sha256 and samples" if decode else "sizes and sha256 (--quick)",
    }
    if getattr(args, "against", None):
        result["against"] = _against(args.directory, args.against)
    return result


def _against(directory: str, published: str) -> dict:
    """The verified dataset's shard hashes against a published ``SHA256SUMS`` (raises on a
    shard that differs or is not published, naming the first few, with their seeds), or its
    splits against a published ``manifest_summary.json`` (:func:`_against_summary`)."""
    from pipeline.dataset.shard_sums import compare_sums, read_sums, shard_entries

    if published.endswith(".json"):
        return _against_summary(directory, published)

    entries = shard_entries(directory)
    comparison = compare_sums(
        {name: entry.sha256 for name, entry in entries.items()}, read_sums(published)
    )
    if not comparison.ok:
        problems = []
        if comparison.differing:
            problems.append(
                f"{len(comparison.differing)} shard(s) differ from {published}: "
                + _first_few(
                    f"{name} (seeds {entries[name].first_seed}-{entries[name].last_seed})"
                    for name in comparison.differing
                )
            )
        if comparison.not_published:
            problems.append(
                f"{len(comparison.not_published)} shard(s) that {published} does not list: "
                + _first_few(comparison.not_published)
            )
        raise RexError(
            f"{directory} is not the published dataset ({comparison.matched} shard(s) match): "
            + "; ".join(problems)
        )
    return {"published": published, "matched": comparison.matched, "not_made": comparison.not_made}


def _against_summary(directory: str, published: str) -> dict:
    """Each split against a published manifest summary; raises naming every split and field
    that differs (a split made only in part is counted as incomplete)."""
    from pipeline.dataset.summary_check import compare_summary

    matches = compare_summary(directory, published)
    differing = [m for m in matches if m.state == "differs"]
    if differing:
        raise RexError(
            f"{directory} is not the published dataset ({published}): "
            + "; ".join(f"{m.split}: " + ", ".join(m.differing) for m in differing)
        )
    return {
        "published": published,
        "splits": {m.split: m.state for m in matches},
        "incomplete": {
            m.split: f"{m.made} of {m.published} shards" for m in matches if m.state == "incomplete"
        },
    }


def _first_few(names, few: int = 5) -> str:
    names = list(names)
    return ", ".join(names[:few]) + (", ..." if len(names) > few else "")


def _stats(args: argparse.Namespace) -> dict:
    splits = split_directories(args.directory)
    if len(splits) > 1:
        return {"directory": args.directory, "splits": {s.name: _split_stats(s) for s in splits}}
    return {"directory": args.directory, **_split_stats(splits[0])}


def _split_stats(directory: Path) -> dict:
    """Counts and class ratios of one split, read through the manifest check."""
    problems, classes, samples, edges = Counter(), Counter(), 0, 0
    total = sum(entry.samples for entry in read_manifest(directory).values())
    progress = ProgressLine(f"rex data stats: {directory.name}", "samples")
    for sample in iter_dataset(directory, checked=True):
        samples += 1
        progress(samples, total)
        problems[sample.instance.problem] += 1
        for labels in sample.labels:
            edges += len(labels)
            classes.update(labels)
    return {
        "samples": samples,
        "edges": edges,
        "problems": dict(problems),
        "class_ratio": {str(c): float(np.round(n / edges, 4)) for c, n in sorted(classes.items())}
        if edges
        else {},
    }


def _progress(args: argparse.Namespace) -> dict | None:
    from pipeline.dataset.config import load_config, saved_config
    from pipeline.dataset.make import lock_holder
    from pipeline.dataset.progress import dataset_progress

    if args.config:
        config = load_config(args.config, args.overrides)
    elif len(args.overrides) == 1 and "=" not in args.overrides[0]:
        config = saved_config(args.overrides[0])
    else:
        raise RexError(
            "rex data progress takes a dataset directory (rex data progress data/tsptw50) or "
            f"--config C [overrides]; got {' '.join(args.overrides) or 'neither'}"
        )
    # whether a job is making it now: shards that stopped coming mean a stopped job, or a slow one
    made_by = lock_holder(config.output)
    progress = dataset_progress(config)
    if args.line:
        by = f"being made by pid {made_by}" if made_by is not None else "no job is making it"
        print(f"{config.output}: {progress.line()}; {by}", flush=True)
        return None
    return {"output": config.output, "being_made_by": made_by, **progress.as_dict()}
