"""Where a dataset's label time goes: LKH solves and exact enumerations by residual size.

``python bench/label_profile.py --problems cvrp50 pctsp50 tsptw50 --instances 6`` routes and
labels the first instances of each shipped config (as its shards do) and splits the labels'
CPU time by the size of each solve's problem (nodes, the depot and a contracted prefix's end
included), so a change aimed at one size range (an exact dynamic program for small residuals,
a warm start for large ones) stands on the share that range really has. Every figure is CPU
seconds (``process_time``) of this process; the share left over is the annotator's own work
around its solves (building the residuals, comparing the answers).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections import defaultdict
from dataclasses import dataclass, field

from dataset_cost import shipped  # bench/, beside this script

import rex.solvers.lkh as lkh
from pipeline.dataset.samples import ShardTools
from rex.annotate import annotate
from rex.problems import generate

#: residual sizes (nodes) reported together: up to an exact DP's reach, medium, large
RANGES = ((0, 8), (9, 14), (15, 25), (26, 40), (41, 10_000))


@dataclass
class SolveTimes:
    """Calls and CPU seconds of one kind of solve ("lkh", "enumerated") per problem size."""

    calls: dict[tuple[str, int], int] = field(default_factory=lambda: defaultdict(int))
    seconds: dict[tuple[str, int], float] = field(default_factory=lambda: defaultdict(float))

    def add(self, kind: str, nodes: int, seconds: float) -> None:
        self.calls[kind, nodes] += 1
        self.seconds[kind, nodes] += seconds


@contextlib.contextmanager
def _timed(times: SolveTimes):
    """Within the block, every LKH run and contracted-model enumeration is timed."""
    run, enumerate_path = lkh.LkhSolver._run, lkh.brute_force_path

    def timed_run(self, problem: str, cvrp: bool = False):
        nodes = int(problem.split("DIMENSION: ", 1)[1].split("\n", 1)[0])
        started = time.process_time()
        try:
            return run(self, problem, cvrp=cvrp)
        finally:
            times.add("lkh", nodes, time.process_time() - started)

    def timed_enumeration(cost, start, free):
        started = time.process_time()
        try:
            return enumerate_path(cost, start, free)
        finally:
            times.add("enumerated", len(free) + 2, time.process_time() - started)

    lkh.LkhSolver._run, lkh.brute_force_path = timed_run, timed_enumeration
    try:
        yield
    finally:
        lkh.LkhSolver._run, lkh.brute_force_path = run, enumerate_path


def profile(name: str, instances: int) -> tuple[float, SolveTimes]:
    """Label ``instances`` routes of config ``name``; (labels CPU-s per instance, solve times)."""
    config = shipped(name)
    tools = ShardTools.for_config(config)
    times = SolveTimes()
    total = 0.0
    for i in range(instances):
        instance = generate(config.problem, config.customers, config.seed + i)
        solution = tools.solver.solve(instance)
        with _timed(times):
            started = time.process_time()
            annotate(instance, solution, tools.annotator)
            total += time.process_time() - started
    return total / instances, times


def report(name: str, instances: int, per_instance: float, times: SolveTimes) -> list[str]:
    """The lines for one config: its labels' cost, then each size range's calls and share."""
    total = per_instance * instances
    lines = [f"{name}: labels {per_instance:.3f} CPU-s per instance ({instances} instances)"]
    accounted = 0.0
    for low, high in RANGES:
        for kind in ("enumerated", "lkh"):
            keys = [k for k in times.calls if k[0] == kind and low <= k[1] <= high]
            if not keys:
                continue
            calls = sum(times.calls[k] for k in keys)
            seconds = sum(times.seconds[k] for k in keys)
            accounted += seconds
            span = f"{low}-{high}" if high < 10_000 else f">= {low}"
            lines.append(
                f"  {kind:10s} {span:>6s} nodes: {calls / instances:5.1f} per instance, "
                f"{1000 * seconds / calls:6.2f} ms each, {100 * seconds / total:5.1f} % of labels"
            )
    lines.append(
        f"  the annotator's own work around its solves: {100 * (1 - accounted / total):.1f} %"
    )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", nargs="+", default=["cvrp50", "pctsp50", "tsptw50"])
    parser.add_argument("--instances", type=int, default=6)
    args = parser.parse_args()
    if args.instances < 1:
        parser.error(f"--instances {args.instances}: expected at least 1")
    for name in args.problems:
        per_instance, times = profile(name, args.instances)
        print("\n".join(report(name, args.instances, per_instance, times)), flush=True)


if __name__ == "__main__":
    main()
