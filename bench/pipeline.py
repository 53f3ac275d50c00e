"""Pipeline benchmark: CPU-seconds per instance and projected CPU-hours of the paper-size datasets.

For each problem (default TSPTW-20, PCTSP-20, PCTSPTW-20, CVRP-20; add
``tsptw50 cvrp50``) three settings are measured on the same instances, in one
run:

- **new**: the shipped config (``configs/data/<problem><N>.yaml``), end to end
  through ``make_shard`` (route, labels, counterfactual samples at their share
  of the dataset, 10K of 158K), plus the exact audit at the share of instances
  it re-labels in the full-size dataset (measured exact labelling CPU);
- **previous**: the settings shipped before (OR-Tools at 500 solutions, 1000
  for CVRP; exact labels), through the same ``make_shard``;
- **reference**: the reference code's settings (OR-Tools GLS 5 s per route,
  per-step LKH labels), solve + label of actual instances.

It also prints the new route solver's mean objective gap to the 5 s GLS and
the agreement of the new labels with exact labels on the same routes.
Figures are CPU seconds (``time.process_time``), which other busy processes
disturb less than wall time; run it on an idle machine for clean numbers.

Usage: ``python bench/pipeline.py [--instances 40] [--cf 10] [--reference-instances 4]
[--problems tsptw20 pctsp20 pctsptw20 cvrp20 tsptw50 cvrp50]``
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time

# run as a script, this file's folder comes first on sys.path and its name would
# shadow the `pipeline` package: drop the folder so the package is found
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]

import numpy as np  # noqa: E402

from pipeline.config import AuditConfig, DataConfig, SolverConfig, load_config  # noqa: E402
from pipeline.generate import (  # noqa: E402
    ShardTools,
    audit_size,
    make_shard,
    shard_count,
    split_sizes,
)
from rex.annotate import annotate, annotate_visited, make_annotator  # noqa: E402
from rex.problems import generate  # noqa: E402
from rex.solvers import OrToolsSolver, make_solver  # noqa: E402

PAPER_ACTUAL = 128_000 + 10_000 + 10_000
PAPER_CF = 10_000
PAPER_INSTANCES = PAPER_ACTUAL + PAPER_CF
GOALS_HOURS = {"tsptw20": 3.0, "pctsp20": 6.0, "pctsptw20": 6.0, "cvrp20": 6.0}
GOALS_HOURS.update(tsptw50=50.0, cvrp50=50.0)


def shipped(name: str, instances: int, cf: int) -> DataConfig:
    """The shipped config of ``name`` resized to ``instances`` train and ``cf`` CF samples."""
    config = load_config(f"configs/data/{name}.yaml")
    config.splits.train, config.splits.val = instances, 0
    config.splits.test = config.splits.cf = cf
    config.shard_size = max(instances, cf)
    config.seed = 70_000  # away from the shipped datasets' seeds
    return config


def previous(config: DataConfig) -> DataConfig:
    """The settings shipped before this change: OR-Tools routes, exact labels, no audit."""
    old = copy.deepcopy(config)
    limit = 1000 if config.problem == "cvrp" else 500
    old.route_solver = SolverConfig("ortools", {"time_limit": None, "solution_limit": limit})
    old.counterfactual.solver = None
    old.annotator = "exact"
    old.audit = AuditConfig(fraction=0.0)
    return old


def audited_share(name: str) -> float:
    """Share of the full-size dataset's instances the exact audit re-labels (1 %, >= 200 per split)."""
    full = load_config(f"configs/data/{name}.yaml")
    audited = total = 0
    for split in ("train", "val", "test", "cf"):
        shards = shard_count(full, split)
        audited += shards * audit_size(full, split, full.shard_size)
        total += split_sizes(full)[split]
    return audited / total if full.annotator != full.audit.annotator else 0.0


def cpu_per_instance(config: DataConfig) -> float:
    """CPU seconds per instance of the whole dataset without the audit, CF at its share."""
    config = copy.deepcopy(config)
    config.audit.fraction = 0.0  # a 40-instance shard would audit far more than 1 %
    tools = ShardTools.for_config(config)
    shares = {}
    for split in ("train", "cf"):
        started = time.process_time()
        made = make_shard(config, split, 0, tools)
        shares[split] = (time.process_time() - started) / max(1, len(made.samples))
    return (shares["train"] * PAPER_ACTUAL + shares["cf"] * PAPER_CF) / PAPER_INSTANCES


def reference(config: DataConfig, count: int) -> tuple[float, float]:
    """CPU s per instance at the reference settings, and the new solver's mean gap to 5 s GLS."""
    gls, lkh = OrToolsSolver(time_limit=5.0), make_annotator("lkh", "per_step")
    ours = make_solver(config.route_solver.name, **config.route_solver.options)
    cpu, gaps = 0.0, []
    for seed in range(count):
        inst = generate(config.problem, config.customers, 80_000 + seed)
        started = time.process_time()
        solution = gls.solve(inst)
        annotate(inst, solution, lkh)
        cpu += time.process_time() - started
        gaps.append(ours.solve(inst).scaled_objective / solution.scaled_objective - 1)
    return cpu / count, float(np.mean(gaps))


def agreement(config: DataConfig, count: int) -> tuple[float, float]:
    """Share of edges where the new labels equal exact labels (on the new routes), and the
    CPU seconds of one exact labelling (what the audit pays per audited instance)."""
    tools = ShardTools.for_config(config)
    exact, same, total, cpu = make_annotator("exact"), 0, 0, 0.0
    for seed in range(count):
        inst = generate(config.problem, config.customers, 90_000 + seed)
        routes = tools.solver.solve(inst).routes
        ours = annotate_visited(inst, routes, tools.annotator).labels
        started = time.process_time()
        truth = annotate_visited(inst, routes, exact).labels
        cpu += time.process_time() - started
        for a, b in zip(ours, truth, strict=True):
            same += sum(x == y for x, y in zip(a, b, strict=True))
            total += len(a)
    return same / total, cpu / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=40, help="actual instances per setting")
    parser.add_argument("--cf", type=int, default=10, help="counterfactual samples per setting")
    parser.add_argument("--reference-instances", type=int, default=4)
    parser.add_argument("--agreement-instances", type=int, default=40)
    parser.add_argument(
        "--new-only", action="store_true", help="skip the previous and reference settings (N = 50)"
    )
    parser.add_argument(
        "--problems",
        nargs="+",
        default=["tsptw20", "pctsp20", "pctsptw20", "cvrp20"],
        choices=sorted(GOALS_HOURS),
    )
    args = parser.parse_args()
    print(
        f"CPU-s per instance (CF samples at their {PAPER_CF} / {PAPER_INSTANCES} share) and "
        f"CPU-hours for {PAPER_INSTANCES} instances; {args.instances} actual + {args.cf} CF "
        f"instances per setting, {args.reference_instances} at the reference settings"
    )
    for name in args.problems:
        new = shipped(name, args.instances, args.cf)
        agree, exact_cpu = agreement(new, args.agreement_instances)
        ours = cpu_per_instance(new) + audited_share(name) * exact_cpu
        if args.new_only:
            print(
                f"{name}: new {ours:.3f} CPU-s/inst -> {ours * PAPER_INSTANCES / 3600:.1f} CPU-h "
                f"(goal <= {GOALS_HOURS[name]:g}); label agreement with exact {100 * agree:.2f} % "
                f"({new.route_solver.name} routes, {new.annotator} labels)",
                flush=True,
            )
            continue
        before = cpu_per_instance(previous(new))
        ref, gap = reference(new, args.reference_instances)
        hours = {k: v * PAPER_INSTANCES / 3600 for k, v in (("new", ours), ("prev", before))}
        hours["ref"] = ref * PAPER_INSTANCES / 3600
        goal = GOALS_HOURS[name]
        print(
            f"{name}: new {ours:.3f} CPU-s/inst -> {hours['new']:.1f} CPU-h "
            f"(goal <= {goal:g}: {'met' if hours['new'] <= goal else 'MISSED'}) | "
            f"previous {before:.3f} -> {hours['prev']:.1f} CPU-h ({before / ours:.1f}x new) | "
            f"reference {ref:.3f} -> {hours['ref']:.1f} CPU-h ({ref / ours:.1f}x new) | "
            f"route gap to 5 s GLS {100 * gap:+.2f} % | label agreement with exact "
            f"{100 * agree:.2f} % ({new.route_solver.name} routes, {new.annotator} labels)",
            flush=True,
        )


if __name__ == "__main__":
    main()
