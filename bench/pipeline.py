"""Pipeline benchmark: instances per second end to end, time shares, projected CPU-hours.

For TSPTW-20 and CVRP-20 at the shipped dataset settings (configs/data/*20.yaml: OR-Tools 500 or 1000
solutions, exact fast annotator): the share of time in route solving,
annotation and shard writing (in-process), instances per second through the
Ray driver with 1 and 2 workers (the scaling ratio), and the projected
CPU-hours of the full paper-size dataset (128K + 10K + 10K + 10K CF) next to
the reference pipeline's cost measured on the same instances (OR-Tools GLS
5 s per route, per-step LKH annotation).

Usage: ``../shared/tools/in-loopback python bench/pipeline.py [--instances 24]``
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

# run as a script, this file's folder comes first on sys.path and its name would
# shadow the `pipeline` package: drop the folder so the package is found
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]

from pipeline.config import load_config  # noqa: E402
from pipeline.ray_driver import run_on_ray, start_ray  # noqa: E402
from pipeline.shards import Sample, write_shard  # noqa: E402
from rex.annotate import annotate, make_annotator  # noqa: E402
from rex.problems import generate  # noqa: E402
from rex.solvers import OrToolsSolver  # noqa: E402

PAPER_INSTANCES = 128_000 + 10_000 + 10_000 + 10_000


def shipped(problem: str):
    """The shipped N = 20 dataset config of ``problem`` (its route solver and annotator)."""
    return load_config(f"configs/data/{problem}20.yaml")


def shares(problem: str, count: int) -> dict[str, float]:
    config = shipped(problem)
    solver = OrToolsSolver(**config.route_solver.options)
    annotator = make_annotator(config.annotator)
    solve = label = write = 0.0
    samples = []
    for seed in range(count):
        inst = generate(problem, 20, 30_000 + seed)
        t0 = time.perf_counter()
        sol = solver.solve(inst)
        t1 = time.perf_counter()
        labels = annotate(inst, sol, annotator)
        t2 = time.perf_counter()
        samples.append(Sample(f"s{seed:06d}", inst, sol.routes, labels.labels, {"seed": seed}))
        solve, label = solve + t1 - t0, label + t2 - t1
    with tempfile.TemporaryDirectory() as directory:
        t0 = time.perf_counter()
        write_shard(directory, 0, samples, "bench")
        write = time.perf_counter() - t0
    total = solve + label + write
    return {
        "solve": solve / total,
        "annotate": label / total,
        "write": write / total,
        "seconds_per_instance": total / count,
    }


def reference_cost(problem: str, count: int) -> float:
    """Seconds per instance of the reference settings: OR-Tools GLS 5 s + per-step LKH labels."""
    solver = OrToolsSolver(time_limit=5.0)
    lkh = make_annotator("lkh", "per_step")
    total = 0.0
    for seed in range(count):
        inst = generate(problem, 20, 30_000 + seed)
        t0 = time.perf_counter()
        sol = solver.solve(inst)
        annotate(inst, sol, lkh)
        total += time.perf_counter() - t0
    return total / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=24)
    parser.add_argument("--reference-instances", type=int, default=3)
    parser.add_argument(
        "--problems", nargs="+", default=["tsptw", "cvrp"], choices=["tsptw", "cvrp"]
    )
    args = parser.parse_args()
    start_ray(num_cpus=2)
    for problem in args.problems:
        share = shares(problem, args.instances)
        rates = {}
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as out:
                config = load_config(
                    f"configs/data/{problem}20.yaml",
                    [
                        f"splits.train={args.instances}",
                        "splits.val=0",
                        "splits.test=0",
                        "splits.cf=0",
                        f"shard_size={max(1, args.instances // 4)}",
                        f"output={out}",
                    ],
                )
                run = run_on_ray(config, workers=workers, progress=open("/dev/null", "w"))
                rates[workers] = run.instances / run.seconds
        reference = reference_cost(problem, args.reference_instances)
        ours_hours = share["seconds_per_instance"] * PAPER_INSTANCES / 3600
        reference_hours = reference * PAPER_INSTANCES / 3600
        print(
            f"{problem}-20: {rates[1]:.2f} inst/s with 1 worker, {rates[2]:.2f} with 2 "
            f"(scaling {rates[2] / rates[1]:.2f}x); time shares solve {100 * share['solve']:.1f} % / "
            f"annotate {100 * share['annotate']:.1f} % / write {100 * share['write']:.2f} %; "
            f"{share['seconds_per_instance']:.3f} CPU-s per instance -> {ours_hours:.1f} CPU-hours "
            f"for {PAPER_INSTANCES} instances; reference settings {reference:.2f} CPU-s per instance "
            f"-> {reference_hours:.1f} CPU-hours ({reference_hours / ours_hours:.1f}x ours)"
        )


if __name__ == "__main__":
    main()
