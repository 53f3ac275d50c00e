"""``rex data verify DIR`` and ``rex data stats DIR``, registered into the ``rex`` command.

The library never imports the pipeline (DESIGN.md); the ``rex`` command finds
this module through the ``rex.commands`` entry point instead.
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from pipeline.shards import iter_dataset, read_manifest, verify
from rex.errors import RexError


def register(subparsers) -> None:
    """Add the ``data`` command group to the ``rex`` parser."""
    data = subparsers.add_parser("data", help="verify or summarise a dataset directory")
    commands = data.add_subparsers(dest="data_command", required=True, parser_class=type(data))
    check = commands.add_parser("verify", help="recompute hashes and counts against the manifest")
    check.add_argument("directory")
    check.set_defaults(handler=_verify)
    stats = commands.add_parser("stats", help="counts and class ratios of a dataset")
    stats.add_argument("directory")
    stats.set_defaults(handler=_stats)


def _verify(args: argparse.Namespace) -> dict:
    report = verify(args.directory)
    if not report.ok:
        raise RexError(f"{args.directory} fails verification: " + "; ".join(report.problems))
    return {"directory": args.directory, "ok": True, "shards": len(report.good)}


def _stats(args: argparse.Namespace) -> dict:
    if not read_manifest(args.directory):
        raise RexError(f"{args.directory} has no manifest.json (not a dataset directory)")
    problems, classes, samples, edges = Counter(), Counter(), 0, 0
    for sample in iter_dataset(args.directory):
        samples += 1
        problems[sample.instance.problem] += 1
        for labels in sample.labels:
            edges += len(labels)
            classes.update(labels)
    return {
        "directory": args.directory,
        "samples": samples,
        "edges": edges,
        "problems": dict(problems),
        "class_ratio": {str(c): float(np.round(n / edges, 4)) for c, n in sorted(classes.items())}
        if edges
        else {},
    }
