"""LKH settings replayed on the very solves a dataset's labels make: time per solve and tour cost.

``python bench/lkh_settings.py --problem tsptw50 --routes 10 --setting 'move_type=3'
--setting 'max_trials=3'`` labels the first routes of the shipped config (as its shards do)
and records every LKH problem the labels hand to LKH; then it solves each recorded problem
again with the shipped LKH options and with each setting (``LkhOptions`` fields over the
shipped ones), twice, and prints the faster pass's CPU milliseconds per solve (``process_time``)
and how many tours cost more or less than the shipped options' tour. It isolates LKH's own
time from the annotator's work; ``bench/label_candidates.py`` measures what a setting does
to the labels themselves.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import time

import numpy as np
from dataset_cost import shipped  # bench/, beside this script

import rex.solvers.lkh as lkh
from pipeline.dataset.samples import ShardTools
from rex.annotate import annotate
from rex.problems import generate


@contextlib.contextmanager
def _recorded(problems: list[tuple[str, bool]]):
    """Within the block every LKH problem (its file text, whether CVRP) is appended to ``problems``."""
    run = lkh.LkhSolver._run

    def recording(self, problem: str, cvrp: bool = False):
        problems.append((problem, cvrp))
        return run(self, problem, cvrp=cvrp)

    lkh.LkhSolver._run = recording
    try:
        yield
    finally:
        lkh.LkhSolver._run = run


def _matrix(problem: str) -> np.ndarray:
    """The explicit cost matrix of an LKH problem file's text."""
    n = int(problem.split("DIMENSION: ", 1)[1].split("\n", 1)[0])
    rows = problem.split("EDGE_WEIGHT_SECTION\n", 1)[1].split("\n")[:n]
    return np.array([[int(x) for x in row.split()] for row in rows], dtype=np.int64)


def _tour_cost(cost: np.ndarray, tour: np.ndarray) -> int:
    nodes = np.asarray(tour, dtype=np.int64)
    nodes = np.where(nodes >= cost.shape[0], 0, nodes)  # a CVRP tour's depot copies are the depot
    closed = nodes if nodes[0] == nodes[-1] else np.append(nodes, nodes[0])
    return int(cost[closed[:-1], closed[1:]].sum())


def _replay(options: lkh.LkhOptions, problems, matrices) -> tuple[float, list[int]]:
    """(CPU seconds of the faster of two passes, tour cost per problem) under ``options``."""
    solver = lkh.LkhSolver(options)
    best, costs = float("inf"), []
    for _ in range(2):
        started = time.process_time()
        tours = [solver._run(text, cvrp=cvrp) for text, cvrp in problems]
        best = min(best, time.process_time() - started)
        costs = [_tour_cost(m, t) for m, t in zip(matrices, tours, strict=True)]
    return best, costs


def _value(text: str) -> int | str:
    """A setting's value: an integer where it reads as one (``max_trials=3``), else the word
    (``candidate_set=popmusic``); ``LkhOptions`` checks both."""
    try:
        return int(text)
    except ValueError:
        return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="tsptw50", help="shipped dataset config name")
    parser.add_argument("--routes", type=int, default=10)
    parser.add_argument(
        "--setting", action="append", default=[], help="space-separated LkhOptions field=value"
    )
    args = parser.parse_args()

    config = shipped(args.problem)
    tools = ShardTools.for_config(config)
    problems: list[tuple[str, bool]] = []
    for i in range(args.routes):
        instance = generate(config.problem, config.customers, config.seed + i)
        solution = tools.solver.solve(instance)
        with _recorded(problems):
            annotate(instance, solution, tools.annotator)
    matrices = [_matrix(text) for text, _ in problems]
    base_options = tools.annotator.solver.options
    base_seconds, base_costs = _replay(base_options, problems, matrices)
    reference = np.array(base_costs)
    print(
        f"{args.problem}: {len(problems)} LKH solves of {args.routes} routes' labels, replayed "
        f"(CPU ms per solve, process_time, faster of 2 passes)"
    )
    print(f"  {'shipped':50s} {1000 * base_seconds / len(problems):6.2f} ms/solve")
    for text in args.setting:
        fields = dict(pair.split("=", 1) for pair in text.split())
        options = dataclasses.replace(base_options, **{k: _value(v) for k, v in fields.items()})
        seconds, costs = _replay(options, problems, matrices)
        mine = np.array(costs)
        gap = 100 * np.mean((mine - reference) / np.maximum(reference, 1))
        print(
            f"  {text:50s} {1000 * seconds / len(problems):6.2f} ms/solve x{base_seconds / seconds:4.2f}"
            f" | tours dearer {int((mine > reference).sum())}, cheaper {int((mine < reference).sum())}"
            f" of {len(mine)}, mean {gap:+.3f} %"
        )


if __name__ == "__main__":
    main()
