"""Pipeline benchmark: where a dataset's CPU time goes, and projected CPU-hours at paper size.

For each dataset config (``configs/data/<name>.yaml``) two settings are
measured on the same instances in one run:

- **shipped**: the config as shipped;
- **baseline**: the settings it replaced, named per config in :data:`BASELINES`
  (N = 50: PyVRP at 500 iterations, 1000 for CVRP, over PyVRP's full
  neighbourhood, LKH on the full distance matrix with the prefix as fixed edges;
  N = 20: OR-Tools routes at 500 solutions, 1000 for CVRP, and exact labels).

Each instance's CPU time is split into the route solve, the labels (per
compared problem: TSP, TSPTW, PCTSP), the counterfactual samples (actual
route, question and counterfactual completion, labels) at their 10K / 158K
share, and the exact audit at the share of instances the full-size dataset
audits. Quality on the same instances: the route's mean objective gap to
PyVRP at 10x the setting's iterations (full neighbourhood), the share of
infeasible routes, and the labels' agreement with exact labels on the same
routes (what the audit measures). Figures are CPU seconds
(``time.process_time``); other busy processes disturb them less than wall
time, but run it on an idle machine for clean numbers.

Usage: ``python bench/dataset_cost.py [--instances 20] [--cf 5] [--problems tsptw50 ...]
[--candidate 'route_solver.options.iterations=250' ...] [--reference-iterations 5000]``: each
candidate (dataset-config overrides) is measured beside the shipped setting on the same
instances; ``--reference-iterations`` gives every setting the same route reference (by
default each setting's reference runs 10x its own iterations, a weaker one for fewer).
"""

from __future__ import annotations

import argparse
import copy
import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.dataset.config import AuditConfig, DataConfig, SolverConfig, load_config
from pipeline.dataset.samples import (
    ShardTools,
    _counterfactual_of,
    audit_size,
    label_rules,
    shard_count,
    split_sizes,
)
from rex.annotate import annotate, annotate_visited, make_annotator
from rex.problems import generate
from rex.solvers import make_solver

PAPER_ACTUAL = 128_000 + 10_000 + 10_000
PAPER_CF = 10_000
PAPER_INSTANCES = PAPER_ACTUAL + PAPER_CF
GOALS_HOURS = {
    "tsptw20": 3.0,
    "pctsp20": 6.0,
    "pctsptw20": 6.0,
    "cvrp20": 6.0,
    "tsptw50": 12.0,
    "pctsp50": 12.0,
    "pctsptw50": 24.0,
    "cvrp50": 12.0,
    # the paper's label rule on the same routes (``--shipped-only``: no baseline of their own)
    "pctsptw50_reference": 24.0,
    "cvrp50_reference": 12.0,
}


def _n50_baseline(iterations: int):
    """The N = 50 settings before the cuts: full neighbourhood, LKH on the full matrix."""

    def apply(config: DataConfig) -> DataConfig:
        config.route_solver = SolverConfig("pyvrp", {"iterations": iterations})
        config.annotator_options = {}
        return config

    return apply


def _n20_baseline(config: DataConfig) -> DataConfig:
    """The N = 20 settings before PyVRP routes and LKH labels: OR-Tools routes, exact labels."""
    limit = 1000 if config.problem == "cvrp" else 500
    config.route_solver = SolverConfig("ortools", {"time_limit": None, "solution_limit": limit})
    config.counterfactual.solver = None
    config.annotator = "exact"
    config.annotator_options = {}
    config.audit = AuditConfig(fraction=0.0)
    return config


BASELINES = {
    "tsptw50": _n50_baseline(500),
    "pctsp50": _n50_baseline(500),
    "pctsptw50": _n50_baseline(500),
    "cvrp50": _n50_baseline(1000),
    **{name: _n20_baseline for name in ("tsptw20", "pctsp20", "pctsptw20", "cvrp20")},
}


@dataclass
class Split:
    """CPU seconds per instance of one setting, by component."""

    route: float = 0.0
    labels: dict[str, float] = field(default_factory=dict)
    cf: float = 0.0  # per CF sample: actual route, question, counterfactual, labels
    audit: float = 0.0  # per audited instance: exact labels
    gap: float = 0.0
    reference: str = "10x iterations"  # what the route gap is measured against
    infeasible: int = 0
    agreement: float = 1.0

    def per_instance(self, audited_share: float) -> float:
        """CPU seconds per instance of the whole dataset (CF and audit at their shares)."""
        actual = self.route + sum(self.labels.values())
        return (actual * PAPER_ACTUAL + self.cf * PAPER_CF) / PAPER_INSTANCES + (
            audited_share * self.audit
        )


def shipped(name: str, overrides: list[str] | None = None) -> DataConfig:
    """The shipped config of ``name`` (with dot-list ``overrides``), seeded away from the
    shipped datasets."""
    config = load_config(f"configs/data/{name}.yaml", overrides)
    config.seed = 70_000
    return config


def audited_share(config: DataConfig) -> float:
    """Share of the full-size dataset's instances the exact audit re-labels (the config's audit)."""
    if config.annotator == config.audit.annotator or config.audit.fraction <= 0:
        return 0.0
    audited = total = 0
    for split in ("train", "val", "test", "cf"):
        audited += sum(
            audit_size(config, split, config.shard_size, index)
            for index in range(shard_count(config, split))
        )
        total += split_sizes(config)[split]
    return audited / total


def reference_solver(options: dict, iterations: int):
    """PyVRP with a config's route options at ``iterations`` over its full neighbourhood and
    without patience: the strong reference a route setting's gap is measured against."""
    return make_solver(
        "pyvrp", **{**options, "iterations": iterations, "neighbours": None, "patience": None}
    )


_REFERENCE: dict[tuple, int] = {}  # (problem, customers, seed, iterations) -> objective


def reference_objective(solver, instance, seed: int, iterations: int) -> int:
    """The strong reference's objective on ``instance`` (solved once per run and setting of
    iterations, so candidates measured against a fixed reference share its solves)."""
    key = (instance.problem, instance.num_nodes, seed, iterations)
    if key not in _REFERENCE:
        _REFERENCE[key] = solver.solve(instance).scaled_objective
    return _REFERENCE[key]


def measure(
    config: DataConfig,
    instances: int,
    cf: int,
    exact_routes: int,
    reference_iterations: int | None = None,
) -> Split:
    """Time every component of ``config`` on ``instances`` actual and ``cf`` CF instances.

    ``reference_iterations``: the route gap's reference runs PyVRP this long (default: 10x
    the setting's iterations; fixed, it is one reference for every setting compared).
    """
    tools = ShardTools.for_config(config)
    options = config.route_solver.options
    iterations = reference_iterations or 10 * options.get("iterations", 100)
    strong = reference_solver(options, iterations) if config.route_solver.name == "pyvrp" else None
    exact = make_annotator("exact", **label_rules(config))
    out = Split()
    same = total = 0
    gaps = []
    for i in range(instances):
        instance = generate(config.problem, config.customers, config.seed + i)
        started = time.process_time()
        solution = tools.solver.solve(instance)
        out.route += time.process_time() - started
        out.infeasible += not instance.evaluate(solution.routes).feasible
        if strong is not None:
            best = reference_objective(strong, instance, config.seed + i, iterations)
            gaps.append(solution.scaled_objective / best - 1)
        before = dict(tools.annotator.cpu_by_kind)
        labels = annotate(instance, solution, tools.annotator).labels
        for kind, cpu in tools.annotator.cpu_by_kind.items():
            out.labels[kind] = out.labels.get(kind, 0.0) + cpu - before.get(kind, 0.0)
        if i < exact_routes:
            started = time.process_time()
            truth = annotate(instance, solution, exact).labels
            out.audit += time.process_time() - started
            for ours, theirs in zip(labels, truth, strict=True):
                same += sum(a == b for a, b in zip(ours, theirs, strict=True))
                total += len(ours)
    keep = config.counterfactual.skipping == "keep"
    for i in range(cf):
        seed = config.seed + 500_000 + i
        instance = generate(config.problem, config.customers, seed)
        started = time.process_time()
        actual = tools.solver.solve(instance)
        _, made, _ = _counterfactual_of(config, seed, instance, actual, tools.cf_solver, keep)
        annotate_visited(instance, made.routes, tools.annotator)
        out.cf += time.process_time() - started
    out.route /= instances
    out.labels = {k: v / instances for k, v in out.labels.items()}
    out.cf /= max(1, cf)
    out.audit /= max(1, min(exact_routes, instances))
    out.gap = float(np.mean(gaps)) if gaps else float("nan")
    if reference_iterations:
        out.reference = f"PyVRP {reference_iterations} iterations"
    out.agreement = same / total if total else float("nan")
    return out


def line(name: str, setting: str, split: Split, share: float) -> str:
    """One printed row of figures."""
    per = split.per_instance(share)
    labels = " + ".join(f"{k} {v:.3f}" for k, v in sorted(split.labels.items())) or "-"
    return (
        f"{name} {setting:8s} {per:.3f} CPU-s/inst -> {per * PAPER_INSTANCES / 3600:5.1f} CPU-h | "
        f"route {split.route:.3f}, labels {labels}, CF {split.cf:.3f}/sample, "
        f"audit {split.audit:.2f}/audited inst x {100 * share:.2f} % | "
        f"route gap to {split.reference} {100 * split.gap:+.3f} %, {split.infeasible} infeasible | "
        f"labels agree with exact {100 * split.agreement:.2f} %"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=20, help="actual instances per setting")
    parser.add_argument("--cf", type=int, default=5, help="counterfactual samples per setting")
    parser.add_argument(
        "--exact-routes", type=int, default=10, help="routes also labelled exactly (agreement)"
    )
    parser.add_argument(
        "--problems", nargs="+", default=["tsptw50", "pctsp50", "pctsptw50", "cvrp50"],
        choices=sorted(GOALS_HOURS),
    )  # fmt: skip
    parser.add_argument("--shipped-only", action="store_true", help="skip the baseline settings")
    parser.add_argument(
        "--candidate", action="append", default=[], metavar="OVERRIDES",
        help="a setting to measure beside the shipped one on the same instances: dataset-config "
        "dot-list overrides separated by spaces, e.g. 'annotator_options.initial_period=10' "
        "(repeatable)",
    )  # fmt: skip
    parser.add_argument(
        "--reference-iterations", type=int, default=None, metavar="N",
        help="measure every setting's route gap against PyVRP at N iterations (default: 10x "
        "each setting's own, which flatters a setting with fewer iterations)",
    )  # fmt: skip
    args = parser.parse_args()
    measured = {"reference_iterations": args.reference_iterations}
    print(
        f"CPU-s per instance of a {PAPER_INSTANCES}-instance dataset (CF samples at their "
        f"{PAPER_CF} share, the exact audit at its share); {args.instances} actual + {args.cf} "
        f"CF instances per setting, {args.exact_routes} of them labelled exactly too",
        flush=True,
    )
    for name in args.problems:
        config = shipped(name)
        share = audited_share(config)
        ours = measure(config, args.instances, args.cf, args.exact_routes, **measured)
        print(line(name, "shipped", ours, share), flush=True)
        goal = GOALS_HOURS[name]
        hours = ours.per_instance(share) * PAPER_INSTANCES / 3600
        verdict = f"goal <= {goal:g} CPU-h: {'met' if hours <= goal else 'MISSED'}"
        if not args.shipped_only and name in BASELINES:
            old = BASELINES[name](copy.deepcopy(config))
            theirs = measure(old, args.instances, args.cf, args.exact_routes, **measured)
            print(line(name, "baseline", theirs, audited_share(old)), flush=True)
            ratio = theirs.per_instance(audited_share(old)) / ours.per_instance(share)
            verdict += f"; shipped is {ratio:.2f}x faster than the baseline"
        print(f"{name}: {verdict}", flush=True)
        for candidate in args.candidate:
            config = shipped(name, candidate.split())
            theirs = measure(config, args.instances, args.cf, args.exact_routes, **measured)
            print(line(name, "candidate", theirs, audited_share(config)), flush=True)
            ratio = ours.per_instance(share) / theirs.per_instance(audited_share(config))
            print(f"{name}: candidate {candidate!r} is {ratio:.2f}x the shipped speed", flush=True)


if __name__ == "__main__":
    main()
